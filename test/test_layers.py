"""The package's layers import one way (read from the sources, every import statement counted,
at the top of a module or inside a function):

- ``core`` (robot model, friction, plants, controller, learners, parameters) imports nothing
  of the project outside ``core``;
- the shared modules ``topics``, ``cdr``, ``bagfile``, ``derived`` and ``liveness`` (the topic
  table, the CDR coders, bag metadata, the topics a bag derives, the time limits: what nodes,
  analysis, the launcher, the tests and the benchmarks share) import only ``core`` and each
  other;
- ``nodes`` (rclpy) and ``analysis`` (the bag reader, reports, sweeps) never import each
  other; ``launch/``'s ``procs``, ``launcher`` and ``play`` (a launcher too) start nodes as
  processes and import no node module;
- only ``nodes`` imports ROS; no module imports itself through others (no cycle).
"""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "frictionga_ros"
SHARED = {"topics", "cdr", "bagfile", "liveness", "derived"}
#: modules of another's layer: ``frictionga play`` is a launcher, ``forked`` part of procs
AS_LAYER = {"play": "launcher", "forked": "procs"}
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
    if parts[1] == "launch":  # procs, launcher, play (a launcher too); the package itself
        return AS_LAYER.get(parts[2], parts[2]) if len(parts) > 2 else "package"
    top = AS_LAYER.get(parts[1], parts[1])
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


#: what a function may import where it is needed rather than at the top of its module, and
#: why (import times measured with python -X importtime / perf_counter on the 2-core machine)
LAZY = {
    "matplotlib": "1.6 s; only the commands that draw figures",
    "distributed": "1.2 s; only a sweep on a Dask cluster",
    "pyarrow": "0.7 s; only the sweep store",
    "tqdm": "0.2 s; only a progress bar",
    "mujoco": "0.6 s; only the MuJoCo plant",
    "rosbags.highlevel": "0.14 s; only a bag reader (report, player)",
    "rosbags.rosbag2": "0.15 s; only reindex (bagfile's writer imports its metadata module)",
    "rosbags.typesys": "only reindex",
    "mcap": "0.08 s; only reindex's stream reader (bagfile's writer imports mcap.writer)",
    "geometry_msgs.msg": "only where tf2_msgs is installed (a ROS install)",
    "frictionga_ros.analysis.runner": "0.75 s (the numba kernels); only the commands that run",
    "frictionga_ros.analysis.batch": "0.6 s (the numba kernels); only a sweep's workers",
    "frictionga_ros.core.plant": "the numba kernels; only a sweep's workers",
    "frictionga_ros.analysis": "the cli and the launcher load a command's module when it runs "
                               "(the report: 1.0 s with matplotlib)",
    "frictionga_ros.core": "the cli's urdf command",
    "frictionga_ros.launch.launcher": "the cli's run command",
    "frictionga_ros.launch.forked": "the cli's run command (its zygote starts before the "
                                    "launcher is imported)",
    "frictionga_ros.launch.play": "the cli's play command",
}


def function_imports() -> list[tuple[str, str]]:
    """(module, imported) for every import statement inside a function of the package."""
    known, out = modules(), []
    for module, path in known.items():
        for fn in ast.walk(ast.parse(path.read_text())):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(fn):
                    if isinstance(node, (ast.Import, ast.ImportFrom)):
                        out += [(module, t) for t in imports_of(module, path, node, known)]
    return out


def imports_of(module: str, path: Path, node, known: dict) -> list[str]:
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    if not node.level:
        return [node.module]
    base = package.split(".")[: len(package.split(".")) - node.level + 1]
    mod = ".".join(base + ([node.module] if node.module else []))
    return [f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names]


def test_imports_sit_at_the_top_unless_a_measured_cost_says_otherwise():
    wrong = [f"{m} imports {t} inside a function" for m, t in function_imports()
             if not any(t == k or t.startswith(k + ".") for k in LAZY)]
    assert not wrong, "\n".join(sorted(wrong))
    assert function_imports()  # the check reads the lazy imports there are


def _self_attributes(tree) -> tuple[set[str], set[str]]:
    """(every self.X used, every self.X assigned) in ``tree``."""
    used, written = set(), set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) \
                and node.value.id == "self":
            used.add(node.attr)
            if isinstance(node.ctx, ast.Store):
                written.add(node.attr)
    return used, written


def test_a_node_class_has_no_mixins():
    """Every node class derives from one class only (rclpy's Node, GraphNode, LockStepNode):
    what a node shares with its siblings comes as objects of its own (guard, final counts,
    handshake, liveness; the recorder's vetting and completeness), whose uses of the node
    are named (the next test), not as fields a sibling mixin happens to set."""
    mixed = []
    for f in sorted((PKG / "nodes").glob("*.py")):
        for cls in (n for n in ast.parse(f.read_text()).body if isinstance(n, ast.ClassDef)):
            if cls.name.endswith("Node") and len(cls.bases) != 1:
                mixed.append(f"{f.name}: {cls.name}({', '.join(map(ast.unparse, cls.bases))})")
    assert not mixed, mixed
    assert any(f.name == "base.py" for f in (PKG / "nodes").glob("*.py"))


def test_no_class_of_the_node_layer_has_more_than_15_methods_of_its_own():
    """Every class of nodes/ (the nodes and their objects) defines at most 15 functions in
    its body (methods, hooks, properties): what grows beyond goes into an object of its own
    (as the free-running clock, wallclock.FreeClock)."""
    big = []
    for f in sorted((PKG / "nodes").glob("*.py")):
        for cls in (n for n in ast.parse(f.read_text()).body if isinstance(n, ast.ClassDef)):
            n = sum(isinstance(m, (ast.FunctionDef, ast.AsyncFunctionDef)) for m in cls.body)
            if n > 15:
                big.append(f"{f.name}: {cls.name} has {n}")
    assert not big, big


def test_no_node_method_is_shadowed_by_an_attribute_of_graphnode():
    """A method of a node class named as an attribute GraphNode.__init__ sets would be
    replaced by that attribute on every instance (a handler named ``parameters`` by the
    node's ``self.parameters``)."""
    base = next(n for n in ast.parse((PKG / "nodes" / "base.py").read_text()).body
                if isinstance(n, ast.ClassDef) and n.name == "GraphNode")
    attributes = _self_attributes(base)[1]
    shadowed = []
    for f in (PKG / "nodes").glob("*.py"):
        for cls in (n for n in ast.parse(f.read_text()).body if isinstance(n, ast.ClassDef)):
            shadowed += [f"{f.name}: {cls.name}.{m.name}" for m in cls.body
                         if isinstance(m, ast.FunctionDef) and m.name in attributes]
    assert not shadowed, shadowed


def test_the_objects_of_a_node_use_of_it_only_what_they_name():
    """The single-publisher guard (nodes/guard.py), the final counts (nodes/status.py), the
    handshake, the free-running plant's clock, and the recorder's vetting and completeness are
    objects of their node: every ``self.node.X`` in each is one of its NODE_USES."""
    from frictionga_ros.nodes.completeness import Completeness
    from frictionga_ros.nodes.guard import PublisherGuard
    from frictionga_ros.nodes.handshake import Handshake
    from frictionga_ros.nodes.status import Counts
    from frictionga_ros.nodes.vetting import Vetting
    from frictionga_ros.nodes.wallclock import FreeClock
    for cls, module in ((PublisherGuard, "guard"), (Counts, "status"), (Vetting, "vetting"),
                        (Completeness, "completeness"), (Handshake, "handshake"),
                        (FreeClock, "wallclock")):
        tree = next(n for n in ast.parse((PKG / "nodes" / f"{module}.py").read_text()).body
                    if isinstance(n, ast.ClassDef) and n.name == cls.__name__)
        used = {n.attr for n in ast.walk(tree)
                if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Attribute)
                and n.value.attr == "node" and isinstance(n.value.value, ast.Name)
                and n.value.value.id == "self"}
        used |= {n.attr for n in ast.walk(tree)  # through a local alias: node = self.node
                 if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name)
                 and n.value.id == "node"}
        assert used and used <= set(cls.NODE_USES), (cls.__name__, used - set(cls.NODE_USES))


def test_no_node_replaces_an_object_graphnode_gives_it():
    """The objects GraphNode.__init__ makes for every node (its guard, its final counts, its
    handshake, its liveness) are not assigned anywhere else in the node layer: a node's own attribute of
    that name would replace the object (the recorder's message counts were ``counts``)."""
    objects = {"guard", "final_counts", "handshake", "liveness"}
    replaced = []
    for f in (PKG / "nodes").glob("*.py"):
        if f.name == "base.py":
            continue
        written = _self_attributes(ast.parse(f.read_text()))[1]
        replaced += [f"{f.name}: self.{a}" for a in sorted(written & objects)]
    assert not replaced, replaced
