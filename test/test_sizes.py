"""No module of the package over 400 lines and no function over 60, except those named here
with why (read from the sources with ast: a function's lines from its ``def`` to its last
statement, docstring included)."""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "frictionga_ros"
MODULE_LINES, FUNCTION_LINES = 400, 60
#: module -> why it is longer
LONG_MODULES: dict[str, str] = {}
#: module:function -> why it is longer
LONG_FUNCTIONS = {
    "cli.py:build_parser": "the argparse declaration of every command: data, one block each",
    "analysis/results.py:write": "the template of docs/results.md, section after section",
    "analysis/compare_pages.py:markdown": "the template of the compare page's tables",
    "analysis/compare_pages.py:law_markdown": "the template of the compensation laws' tables",
    "core/description.py:urdf": "the URDF's XML template",
}


def sizes():
    modules, functions = {}, {}
    for f in PKG.rglob("*.py"):
        rel = f.relative_to(PKG).as_posix()
        src = f.read_text()
        modules[rel] = src.count("\n")
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                functions[f"{rel}:{node.name}"] = node.end_lineno - node.lineno + 1
    return modules, functions


def test_no_module_over_400_lines_and_no_function_over_60_but_the_named_ones():
    modules, functions = sizes()
    long_m = {m for m, n in modules.items() if n > MODULE_LINES}
    long_f = {f for f, n in functions.items() if n > FUNCTION_LINES}
    assert long_m <= set(LONG_MODULES), sorted(long_m - set(LONG_MODULES))
    assert long_f <= set(LONG_FUNCTIONS), sorted(long_f - set(LONG_FUNCTIONS))
    # an exception that no longer is one goes from the list
    assert set(LONG_MODULES) <= long_m, sorted(set(LONG_MODULES) - long_m)
    assert set(LONG_FUNCTIONS) <= long_f, sorted(set(LONG_FUNCTIONS) - long_f)
