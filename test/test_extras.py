"""The optional features (core/extras.py): each guard, with its package hidden, is one line
naming the extra and exit status 2 before anything starts; and the core install alone, in a
scratch venv, runs the in-process case and the nodes' --help with no optional package."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from frictionga_ros.launch import launcher
from frictionga_ros.cli import main
from frictionga_ros.core import extras

ROOT = Path(__file__).resolve().parent.parent


def hide(monkeypatch, module: str) -> None:
    """Make ``import module`` fail as if the package were not installed."""
    for name in [m for m in sys.modules if m == module or m.startswith(module + ".")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, module, None)


@pytest.mark.parametrize("feature", sorted(extras.FEATURES))
def test_each_guard_names_the_feature_the_package_and_the_command(monkeypatch, feature):
    what, module, package, extra = extras.FEATURES[feature]
    hide(monkeypatch, module)
    with pytest.raises(extras.MissingExtra) as err:
        extras.need(feature)
    line = str(err.value)
    assert "\n" not in line and what in line and package in line
    assert f"frictionga_ros[{extra}]" in line


@pytest.mark.parametrize("module,argv,words", [
    ("mujoco", ["sim", "--case", "case1", "--set", "engine=mujoco", "--out", "OUT"],
     "frictionga_ros[mujoco]"),
    ("pyarrow", ["sweep", "table-iv", "--out", "OUT", "--no-progress"], "frictionga_ros[sweep]"),
])
def test_the_command_says_one_line_and_exits_2_writing_nothing(monkeypatch, tmp_path, capsys,
                                                              module, argv, words):
    hide(monkeypatch, module)
    out = tmp_path / "out"
    assert main([a if a != "OUT" else str(out) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert not out.exists() or not any(out.iterdir())


def test_a_live_run_without_the_live_extra_stops_before_any_node(monkeypatch, tmp_path, capsys):
    hide(monkeypatch, "foxglove")
    assert launcher.main(["--live", "case1", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "frictionga_ros[live]" in err, err
    assert not (tmp_path / "run" / "logs").exists()


def test_the_viewer_without_the_live_extra_exits_2_with_one_line(monkeypatch, capsys):
    hide(monkeypatch, "foxglove")
    from frictionga_ros.nodes import viewer
    with pytest.raises(SystemExit) as done:
        viewer.main([])
    assert done.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "frictionga_ros[live]" in err, err


@pytest.mark.graph
@pytest.mark.slow
def test_the_core_install_runs_the_case_and_the_nodes_with_no_optional_package(tmp_path):
    """scripts/env.sh with the default extras (ros) in a scratch venv, as the quick start
    sets up: the in-process case, the four nodes' --help, and none of the extras' packages."""
    venv = tmp_path / "venv"
    env = {**os.environ, "FRICTIONGA_VENV": str(venv), "FRICTIONGA_EXTRAS": "ros"}
    env.pop("VIRTUAL_ENV", None)
    script = (f"source {ROOT / 'scripts' / 'env.sh'} && frictionga sim --case case1 --set "
              f"duration=0.5 --out {tmp_path / 'sim'}"
              + "".join(f" && {n} --help > /dev/null" for n in
                        ("plant", "controller", "learner", "recorder"))
              + " && python -c \"import importlib.util as u; print([m for m in ('mujoco', "
                "'pyarrow', 'distributed', 'foxglove', 'pytest', 'websockets') "
                "if u.find_spec(m)])\"")
    proc = subprocess.run(["bash", "-c", script], capture_output=True, text=True, env=env,
                          timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "[]", proc.stdout
    assert (tmp_path / "sim" / "summary.json").is_file()
    assert (venv / ".frictionga-installed").read_text().split() == ["ros"]
