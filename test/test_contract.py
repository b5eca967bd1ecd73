"""Rules across the whole code base: the core is ROS-free, each topic name is written once
(in frictionga_ros/topics.py), and the README's topic table agrees with it."""
import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from frictionga_ros import topics

ROOT = Path(__file__).resolve().parent.parent
CORE = sorted(p.stem for p in (ROOT / "frictionga_ros" / "core").glob("*.py")
              if p.stem != "__init__")
FORBIDDEN = ("rclpy", "rosbags", "mcap", "matplotlib", "subprocess")


@pytest.mark.graph
def test_no_core_module_imports_ros_bags_plots_or_processes():
    """Every core module imported in one fresh interpreter: none of them, nor anything they
    import, loads a forbidden module (one interpreter for all: what any of them pulls in
    would be in this one's sys.modules; test_layers names the importer from the sources)."""
    code = ("import sys; " + "; ".join(f"import frictionga_ros.core.{m}" for m in CORE)
            + f"; print(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]", f"the core pulls in {out.stdout}"


def _literals(path: Path):
    """Every string literal of a module that is not a docstring, with its line."""
    tree = ast.parse(path.read_text())
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            yield node.lineno, node.value


def test_each_topic_name_is_written_once_in_the_code():
    sources = [p for d in ("frictionga_ros", "benchmarks") for p in (ROOT / d).rglob("*.py")]
    sources += list((ROOT / "scripts").glob("*.sh"))
    found = {t.name: [] for t in topics.TABLE}
    for path in sources:
        if path.suffix == ".py":
            items = list(_literals(path))
        else:  # shell: every line that is not a comment
            items = [(i, line) for i, line in enumerate(path.read_text().splitlines(), 1)
                     if not line.lstrip().startswith("#")]
        for line, text in items:
            for name in found:
                # the name as a literal of its own, or under the root namespace in any text
                default = "/" + name.lstrip("/")
                if text.strip() in (name, default) or \
                        re.search(r"(?<![\w/])" + re.escape(default) + r"(?![\w/])", text):
                    found[name].append(f"{path.relative_to(ROOT)}:{line}")
    for name, places in found.items():
        assert places == ["frictionga_ros/topics.py:" + places[0].split(":")[1]], (name, places)


def test_the_readme_topic_table_is_the_code_s():
    rows = {}
    for line in (ROOT / "README.md").read_text().splitlines():
        m = re.match(r"\| `(/[\w/]+)` \| ([\w/]+) \| ([^|]+) \|", line)
        if m:
            rows[m.group(1)] = (m.group(2), m.group(3).strip())
    assert set(rows) == {t.default for t in topics.TABLE}  # as under the root namespace
    for t in topics.TABLE:
        pkg, _, name = t.type.split("/")
        assert rows[t.default][0] == f"{pkg}/{name}", t.name
        assert rows[t.default][1] == t.publisher, t.name
