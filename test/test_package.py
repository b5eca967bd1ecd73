"""The package as others install it: every third-party import under its rosdep key in
package.xml and its PyPI name in setup.py, and nothing declared that nothing imports."""
import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from frictionga_ros.core import extras

ROOT = Path(__file__).resolve().parent.parent
OWN = {"frictionga_ros", "benchmarks", "conftest"}
# top-level module -> (rosdep key, PyPI requirement or None for ROS 2 itself)
KEYS = {
    "rclpy": ("rclpy", None), "rcl_interfaces": ("rcl_interfaces", None),
    "builtin_interfaces": ("builtin_interfaces", None), "std_msgs": ("std_msgs", None),
    "sensor_msgs": ("sensor_msgs", None), "geometry_msgs": ("geometry_msgs", None),
    "rosgraph_msgs": ("rosgraph_msgs", None), "diagnostic_msgs": ("diagnostic_msgs", None),
    "tf2_msgs": ("tf2_msgs", None), "ament_index_python": ("ament_index_python", None),
    "numpy": ("python3-numpy", "numpy"), "numba": ("python3-numba", "numba"),
    "llvmlite": ("python3-llvmlite-pip", "llvmlite"),
    "yaml": ("python3-yaml", "pyyaml"), "matplotlib": ("python3-matplotlib", "matplotlib"),
    "tqdm": ("python3-tqdm", "tqdm"), "rosbags": ("python3-rosbags-pip", "rosbags"),
    "pytest": ("python3-pytest", "pytest"), "hypothesis": ("python3-hypothesis", "hypothesis"),
    "mcap": ("python3-mcap-pip", "mcap"),
    "mcap_ros2": ("python3-mcap-ros2-support-pip", "mcap-ros2-support"),
    "urdf_parser_py": ("urdfdom_py", "urdf-parser-py"),
    "pyarrow": ("python3-pyarrow-pip", "pyarrow"),
    "distributed": ("python3-dask-distributed-pip", "dask"),
    "mujoco": ("python3-mujoco-pip", "mujoco"),
    "foxglove": ("python3-foxglove-sdk-pip", "foxglove-sdk"),
    "websockets": ("python3-websockets", "websockets"),
}


def imports(paths) -> set[str]:
    """Top-level modules imported by absolute imports anywhere in the files (also inside
    functions, and module names in `python -c` strings)."""
    found = set()
    for path in paths:
        text = path.read_text()
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split(".")[0])
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                found |= set(re.findall(r"\bfrom (\w+)[\w.]* import\b", node.value))
    return {m for m in found if m not in sys.stdlib_module_names and m not in OWN}


def depends() -> dict[str, set[str]]:
    root = ET.parse(ROOT / "package.xml").getroot()
    out = {}
    for tag in ("exec_depend", "test_depend", "depend", "build_depend"):
        out[tag] = {e.text.strip() for e in root.findall(tag)}
    return out


def requirements() -> tuple[set[str], set[str]]:
    """(install_requires, extras) of setup.py, as bare project names."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call)
                and getattr(n.func, "id", "") == "setup")
    kw = {k.arg: ast.literal_eval(k.value) for k in call.keywords
          if k.arg in ("install_requires", "extras_require")}

    def bare(reqs):
        return {re.split(r"[\[<>=!~ ]", r, maxsplit=1)[0].lower() for r in reqs}
    return bare(kw["install_requires"]), bare(sum(kw["extras_require"].values(), []))


#: the modules of the optional features (frictionga_ros/core/extras.py): an extra of setup.py
#: and a test_depend of package.xml (optional at run time), never a requirement of the core
OPTIONAL = {module for _, module, _, _ in extras.FEATURES.values()}


def package_imports() -> set[str]:
    """What the package imports: its import statements, and the optional features' modules,
    which it imports through extras.need."""
    return imports((ROOT / "frictionga_ros").rglob("*.py")) | OPTIONAL


def test_every_import_of_the_package_has_its_rosdep_key_and_its_requirement():
    run = package_imports()
    unknown = run - set(KEYS)
    assert not unknown, f"imports without a key in this test's table: {unknown}"
    dep = depends()
    missing = {KEYS[m][0] for m in run - OPTIONAL} - dep["exec_depend"]
    assert not missing, f"package.xml lacks exec_depend {missing}"
    optional = {KEYS[m][0] for m in run & OPTIONAL}
    assert optional <= dep["test_depend"] and not optional & dep["exec_depend"], optional
    install, extra = requirements()
    pypi = {KEYS[m][1] for m in run - OPTIONAL if KEYS[m][1]}
    assert pypi <= install, f"setup.py install_requires lacks {pypi - install}"
    opt = {KEYS[m][1] for m in run & OPTIONAL}
    assert opt <= extra and not opt & install, opt


def test_every_import_of_the_tests_and_benchmarks_is_declared_for_testing():
    used = imports(list((ROOT / "test").glob("*.py")) + list((ROOT / "benchmarks").glob("*.py")))
    unknown = used - set(KEYS)
    assert not unknown, f"imports without a key in this test's table: {unknown}"
    dep = depends()
    missing = {KEYS[m][0] for m in used} - dep["exec_depend"] - dep["test_depend"]
    assert not missing, f"package.xml lacks test_depend {missing}"
    install, extras = requirements()
    pypi = {KEYS[m][1] for m in used if KEYS[m][1]}
    assert pypi <= install | extras, f"setup.py lacks {pypi - install - extras}"


def test_nothing_is_declared_that_nothing_imports():
    everything = package_imports() | imports(list((ROOT / "test").glob("*.py"))
                                             + list((ROOT / "benchmarks").glob("*.py")))
    keys = {KEYS[m][0] for m in everything}
    dep = depends()
    assert dep["exec_depend"] | dep["test_depend"] == keys
    assert not dep["depend"] and not dep["build_depend"]


def test_ros_wheels_are_an_extra_not_a_requirement():
    """pip install . inside a sourced ROS install must not pull a second rclpy."""
    install, extras = requirements()
    assert not [r for r in install if r.startswith("ros-")]
    assert "ros-jazzy-rclpy" in extras
    assert "FRICTIONGA_EXTRAS=ros,test,all" in (ROOT / "scripts" / "test.sh").read_text()
