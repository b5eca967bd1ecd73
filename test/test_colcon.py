"""The package as ROS 2 builds it: colcon into a temporary workspace, the layout `ros2 run`
expects (lib/<pkg>/<node>, the ament index marker, share/<pkg>/config), and a node started
from that install."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from frictionga_ros.launch.procs import Domain

ROOT = Path(__file__).resolve().parent.parent
NODES = ("plant", "controller", "learner", "recorder", "player", "frictionga")


@pytest.mark.graph
def test_colcon_build_installs_the_ros2_run_layout(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "frictionga_ros").symlink_to(ROOT)
    colcon = Path(sys.executable).parent / "colcon"
    proc = subprocess.run([str(colcon), "build", "--base-paths", "src", "--build-base", "build",
                           "--install-base", "install"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    prefix = tmp_path / "install" / "frictionga_ros"
    for node in NODES:
        exe = prefix / "lib" / "frictionga_ros" / node
        assert exe.is_file() and os.access(exe, os.X_OK), exe
    assert (prefix / "share/ament_index/resource_index/packages/frictionga_ros").is_file()
    assert (prefix / "share/frictionga_ros/package.xml").is_file()
    configs = {p.name for p in (prefix / "share/frictionga_ros/config").iterdir()}
    assert configs == {f"{c}.yaml" for c in
                       ("case1", "case2", "case3", "case4", "case5", "no_compensation",
                        "recommended", "sensors")} \
        | {"frictionga_arm.urdf", "foxglove_layout.json", "fastdds_loopback.xml",
           "fastdds_writers.xml"}
    share = prefix / "share/frictionga_ros/config"
    assert (share / "frictionga_arm.urdf").read_text() == \
        (ROOT / "config/frictionga_arm.urdf").read_text()
    assert (share / "foxglove_layout.json").read_text() == \
        (ROOT / "config/foxglove_layout.json").read_text()

    # what `ros2 run frictionga_ros plant` does: find the prefix through the ament index
    site = next(prefix.glob("lib/python3*/site-packages"))
    dom = Domain()
    env = dom.env({**os.environ, "AMENT_PREFIX_PATH": str(prefix), "PYTHONPATH": str(site)})
    try:
        where = subprocess.run(
            [sys.executable, "-c", "from ament_index_python.packages import get_package_prefix;"
             "from frictionga_ros.core import params; print(get_package_prefix('frictionga_ros'));"
             "print(params.__file__); print(params.config_dir())"],
            capture_output=True, text=True, env=env, timeout=60, cwd=tmp_path)
        lines = where.stdout.split()
        assert lines[0] == str(prefix), where.stderr
        assert lines[1].startswith(str(site)) and lines[2].startswith(str(prefix))
        run = subprocess.run([str(prefix / "lib/frictionga_ros/plant"), "--ros-args",
                              "-p", "startup_timeout:=1.0"], capture_output=True, text=True,
                             env=env, timeout=60, cwd=tmp_path)
    finally:
        dom.release()
    assert run.returncode == 1
    assert "waiting for /learner, /controller to be ready; 2 subscribers of /joint_states" \
        in run.stderr
