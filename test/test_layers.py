"""The package's layers import one way (read from the sources, every import statement counted,
at the top of a module or inside a function):

- ``core`` (robot model, friction, plants, controller, learners, parameters) imports nothing
  of the project outside ``core``;
- the shared modules ``topics``, ``cdr`` and ``bagfile`` (the topic table, the CDR coders,
  bag metadata: what nodes and analysis both need) import only ``core`` and each other;
- ``nodes`` (rclpy) and ``analysis`` (the bag reader, reports, sweeps) never import each
  other; ``procs`` and ``launcher`` start nodes as processes and import no node module;
- only ``nodes`` imports ROS; no module imports itself through others (no cycle).
"""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "frictionga_ros"
SHARED = {"topics", "cdr", "bagfile"}
#: layer -> the layers it may import
ALLOWED = {
    "core": {"core"},
    "shared": {"core", "shared"},
    "nodes": {"core", "shared", "nodes"},
    "analysis": {"core", "shared", "analysis"},
    "procs": {"core", "shared", "analysis", "procs"},
    "launcher": {"core", "shared", "analysis", "procs", "launcher"},
    "cli": {"core", "shared", "analysis", "procs", "launcher", "cli"},
}
ROS = ("rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs", "geometry_msgs", "diagnostic_msgs",
       "tf2_msgs", "rosgraph_msgs", "builtin_interfaces")


def modules() -> dict[str, Path]:
    out = {}
    for f in PKG.rglob("*.py"):
        parts = f.relative_to(PKG.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return out


def layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "package"
    top = parts[1]
    return "shared" if top in SHARED else top


def imports(module: str, path: Path, known: dict) -> set[str]:
    """Every module ``module`` imports (the project's as module names, others as their top
    package), wherever the import statement is."""
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            names = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names]
        else:
            continue
        for name in names:
            if name.startswith("frictionga_ros"):
                while name not in known and "." in name:
                    name = name.rsplit(".", 1)[0]
            else:
                name = name.split(".")[0]
            if name != module:
                found.add(name)
    return found


def graph() -> dict[str, set[str]]:
    known = modules()
    return {m: imports(m, f, known) for m, f in known.items()}


def test_each_layer_imports_only_the_layers_below_it():
    wrong = []
    for module, targets in graph().items():
        if layer(module) == "package":
            continue
        for t in targets:
            if t.startswith("frictionga_ros") and layer(t) not in ALLOWED[layer(module)] \
                    and layer(t) != "package":
                wrong.append(f"{module} imports {t}")
    assert not wrong, "\n".join(sorted(wrong))


def test_only_the_nodes_import_ros():
    wrong = [f"{m} imports {t}" for m, targets in graph().items() for t in targets
             if t in ROS and layer(m) != "nodes"]
    assert not wrong, "\n".join(sorted(wrong))


def test_no_import_cycle():
    edges = {m: {t for t in ts if t.startswith("frictionga_ros")} for m, ts in graph().items()}
    cycles, state = [], {}

    def visit(m, path):
        state[m] = "open"
        for t in sorted(edges.get(m, ())):
            if state.get(t) == "open":
                cycles.append(" -> ".join(path[path.index(t):] + [t]))
            elif t not in state:
                visit(t, path + [t])
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])
    assert not cycles, "\n".join(cycles)


def test_the_checks_see_the_package():
    """The graph these tests read holds the layers and the edges they are about."""
    g = graph()
    assert {layer(m) for m in g} >= {"core", "shared", "nodes", "analysis", "procs", "launcher", "cli"}
    assert "frictionga_ros.core.params" in g["frictionga_ros.nodes.status"]
    assert "rclpy" in g["frictionga_ros.nodes.base"]
    assert "frictionga_ros.cdr" in g["frictionga_ros.analysis.reindex"]
