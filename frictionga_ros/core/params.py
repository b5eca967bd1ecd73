"""The one parameter table of the project.

Every parameter a node declares, every ``frictionga sim --set NAME=VALUE`` and every key of a
case file in ``config/`` is a row of :data:`SPECS`. The case files are ROS 2 parameter files
(``/**: ros__parameters: ...``) so that the same file serves ``--ros-args --params-file`` and
the ROS-free core. Defaults follow Tables I-III of the paper and docs/paper.md.
"""
from __future__ import annotations

import difflib
import os
import sys
from dataclasses import fields, make_dataclass
from pathlib import Path
from typing import Any

import yaml

PACKAGE = "frictionga_ros"


from .spec import InputError, ParameterError, Spec  # noqa: F401 - the table's API, here as before
from .table import (  # noqa: F401 - the table's API, here as before
    COMPENSATIONS,
    ENGINES,
    FRICTION_MODELS,
    INDEXINGS,
    LAWS,
    LEARNERS,
    MAX_SAMPLES,
    PREDICTORS,
    TORQUES,
    MUJOCO_FRICTION,
    NODES,
    SELECTIONS,
    SPECS,
)


class Params:
    """A validated, frozen parameter set: one typed field per row that its owner takes.

    ``validate(values)`` gives the in-process run's set (every row of the run, no node-only
    row), ``validate(values, node)`` a node's (exactly the rows it declares): a learner's has
    no ``mu``, reading it raises AttributeError. Built by :func:`params_class`.
    """

    __slots__ = ()

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @property
    def learning_samples(self) -> int:
        """Samples of the learning period, N * N_gen (eq 20)."""
        return self.population * self.generations

    @property
    def samples(self) -> int:
        """Control samples of the run: the duration, or the learning period."""
        if self.duration > 0.0:
            return int(round(self.duration / self.dt))
        return self.learning_samples


def rows(node: str | None = None) -> list[Spec]:
    """The rows a node declares, or (None) the rows of the in-process run."""
    if node is None:
        return [s for s in SPECS.values() if not s.node_only]
    if node not in NODES:
        raise ValueError(f"unknown node {node!r}")
    return [s for s in SPECS.values() if node in s.takes]


_CLASSES: dict[str | None, type] = {}


def params_class(node: str | None = None) -> type:
    """The frozen dataclass of a node's (or the run's) parameters; picklable by name."""
    if node not in _CLASSES:
        name = f"{(node or 'run').title()}Params"
        cls = make_dataclass(name, [(s.name, s.kind) for s in rows(node)], bases=(Params,),
                             frozen=True, slots=True)
        cls.__module__ = __name__
        globals()[name] = cls
        _CLASSES[node] = cls
    return _CLASSES[node]


def defaults(node: str | None = None) -> dict[str, Any]:
    return {s.name: s.default for s in rows(node)}


def validate(values: dict[str, Any], node: str | None = None) -> Params:
    """Check every name and value and the relations between them; the Params of ``node``
    (None: the in-process run). Rows that only other nodes take are left out; a name that
    is no row of the table is an error."""
    mine = {s.name for s in rows(node)}
    out = defaults(node)
    if values.get("compensation") == "ga":  # the spelling of version 0.1
        values = {**values, "compensation": "learner"}
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is None:
            raise ParameterError(unknown_message(name))
        if name in mine:
            out[name] = spec.check(value)
    for lo, hi in (("mu_min", "mu_max"), ("sigma_min", "sigma_max")):
        if lo in out and out[lo] >= out[hi]:
            raise ParameterError(f"parameter '{lo}' = {out[lo]} must be below '{hi}' = {out[hi]}")
    if out.get("fitness_indexing") == "residual" and out.get("learner", "ga_delayed") != "ga_delayed":
        raise ParameterError(f"parameter 'fitness_indexing' = 'residual' is only for learner "
                             f"ga_delayed (learner = {out['learner']!r}: the paper's ga keeps "
                             f"eq 17)")
    if out.get("assumed_delay", -1.0) != -1.0 and out["assumed_delay"] < 0.0:
        raise ParameterError(f"parameter 'assumed_delay' = {out['assumed_delay']} is not "
                             f"accepted: it takes -1 (loop_delay) or a delay in [0, 1] s")
    if out.get("loop_delay", 0.0) + out.get("loop_delay_jitter", 0.0) > 1.0:
        raise ParameterError(f"parameters 'loop_delay' = {out['loop_delay']} and "
                             f"'loop_delay_jitter' = {out['loop_delay_jitter']} give delays "
                             f"beyond 1 s")
    simulated = (out.get("loop_delay", 0.0) > 0.0 or out.get("loop_delay_jitter", 0.0) > 0.0
                 or out.get("loop_delay_trace", ""))
    if out.get("free_running") and simulated:
        raise ParameterError("parameter 'free_running' = true takes no simulated delay "
                             "('loop_delay', 'loop_delay_jitter', 'loop_delay_trace'): its "
                             "delays are the transport's own")
    if "dt" in out:  # what a run would allocate: a trace of some 13 floats a sample
        runs = {"duration / dt": round(out["duration"] / out["dt"])}
        if "population" in out:
            runs["population x generations"] = out["population"] * out["generations"]
        for what, n in runs.items():
            if n > MAX_SAMPLES:
                raise ParameterError(f"{what} = {n:,} samples is more than a run may hold "
                                     f"({MAX_SAMPLES:,}); lower 'duration', 'population' or "
                                     f"'generations', or raise 'dt'")
    if out.get("engine") == "mujoco" and out["friction_model"] not in MUJOCO_FRICTION:
        raise ParameterError(f"parameter 'friction_model' = {out['friction_model']!r} is not "
                             f"available with engine mujoco: it takes "
                             f"{' or '.join(MUJOCO_FRICTION)}")
    if out.get("engine") == "mujoco" and out["mujoco_timeconst"] < 2 * out["dt"] / out[
            "mujoco_substeps"]:
        raise ParameterError(f"parameter 'mujoco_timeconst' = {out['mujoco_timeconst']} s is "
                             f"below 2 MuJoCo steps (2 dt / mujoco_substeps = "
                             f"{2 * out['dt'] / out['mujoco_substeps']:g} s): MuJoCo's contact "
                             f"is unstable there; raise it or 'mujoco_substeps'")
    if "surface_x2" in out:
        reach = out["l1"] + out["l2"]
        if out["surface_x2"] >= reach:
            raise ParameterError(f"parameter 'surface_x2' = {out['surface_x2']} is out of "
                                 f"reach: it must be below l1 + l2 = {reach}")
    return params_class(node)(**out)


def safe_name(text: str) -> str:
    """``text`` as a name fit for a path component or markdown: letters, digits, '-', '_' and
    '.' kept (no leading '.'), anything else '_'."""
    out = "".join(c if c.isalnum() or c in "-_." else "_" for c in text).lstrip(".")
    return out or "_"


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``NAME=VALUE`` (from --set) and convert VALUE with the parameter's type."""
    if "=" not in text:
        raise ParameterError(f"--set takes NAME=VALUE, got {text!r}")
    name, raw = text.split("=", 1)
    name = name.strip()
    spec = SPECS.get(name)
    if spec is None:
        raise ParameterError(unknown_message(name))
    return name, spec.check(raw.strip())


def config_dir() -> Path:
    """The folder of the case files: installed share/ folder, or the source tree's config/."""
    env = os.environ.get("FRICTIONGA_CONFIG_DIR")
    candidates = [Path(env)] if env else []
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / PACKAGE / "config")
    candidates.append(Path(__file__).resolve().parents[2] / "config")
    candidates.append(Path(sys.prefix) / "share" / PACKAGE / "config")
    for c in candidates:
        if (c / "case1.yaml").is_file():
            return c
    raise ParameterError("no case files found: looked in " + ", ".join(map(str, candidates)))


def case_names() -> list[str]:
    return sorted(p.stem for p in config_dir().glob("*.yaml"))


WILDCARD = "/**"


def read_yaml(text: str):
    """YAML's safe subset read by libyaml's parser where PyYAML has it (the same objects as
    ``yaml.safe_load``, about 10 times faster: a bag's metadata.yaml 5 ms instead of 48)."""
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def read_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """The sections of a ROS 2 parameter file: ``{"/**": {...}, "plant": {...}, ...}``, each
    section's ``ros__parameters``. Node keys may be written ``plant`` or ``/plant``."""
    path = Path(path)
    try:
        doc = read_yaml(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f"{path} is not a readable ROS 2 parameter file "
                             f"({type(exc).__name__}: {exc})") from None
    if not isinstance(doc, dict):
        raise ParameterError(f"{path} is not a ROS 2 parameter file: no mapping of node names")
    sections: dict[str, dict[str, Any]] = {}
    for key, body in doc.items():
        name = WILDCARD if key == WILDCARD else str(key).lstrip("/")
        if name != WILDCARD and name not in NODES:
            raise ParameterError(f"{path} is not a ROS 2 parameter file of this graph: section "
                                 f"'{key}' names no node of it (nodes: {', '.join(NODES)}, or "
                                 f"'/**' for all)")
        section = body.get("ros__parameters") if isinstance(body, dict) else None
        if not isinstance(section, dict):
            raise ParameterError(f"{path}: section '{key}' has no 'ros__parameters' mapping")
        sections[name] = {**sections.get(name, {}), **section}
    if not sections:
        raise ParameterError(f"{path} holds no parameters")
    return sections


def node_values(sections: dict[str, dict[str, Any]], node: str) -> dict[str, Any]:
    """What a node reads of a parameter file: the '/**' section, then its own over it."""
    return {**sections.get(WILDCARD, {}), **sections.get(node, {})}


def run_values(sections: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The in-process run's values of a parameter file: each row as the node that takes it
    reads it; an error when two nodes would read one row differently."""
    out = dict(sections.get(WILDCARD, {}))
    seen: dict[str, tuple[str, Any]] = {}
    for node in NODES:
        for name, value in sections.get(node, {}).items():
            spec = SPECS.get(name)
            if spec is None:
                raise ParameterError(f"unknown parameter '{name}' in section '{node}'")
            if node not in spec.takes:
                raise ParameterError(f"parameter '{name}' in section '{node}': the {node} does "
                                     f"not take it (taken by {', '.join(spec.takes)})")
            if name in seen and seen[name][1] != value:
                raise ParameterError(f"parameter '{name}' is {seen[name][1]!r} for the "
                                     f"{seen[name][0]} but {value!r} for the {node}")
            seen[name] = (node, value)
            out[name] = value
    return out


def case_path(name: str) -> Path:
    """The parameter file of a case name (config/NAME.yaml) or a path ending in .yaml."""
    path = Path(name)
    if path.suffix in (".yaml", ".yml"):
        return path
    names = case_names()
    if name not in names:
        raise ParameterError(f"unknown case '{name}'; known cases: {', '.join(names)}")
    return config_dir() / f"{name}.yaml"


def load_case(name: str, overrides: dict[str, Any] | None = None,
              node: str | None = None) -> Params:
    """The validated parameter set of case ``name`` (a case name or a .yaml path) with
    ``overrides`` applied: the in-process run's, or (``node``) what that node reads."""
    sections = read_params_file(case_path(name))
    values = run_values(sections) if node is None else node_values(sections, node)
    values.update(overrides or {})
    return validate(values, node)


for _node in (None,) + NODES:  # every Params class exists at import, so pickles resolve by name
    params_class(_node)


def qos_override_message(name: str) -> str:
    """Why a ``qos_overrides.*`` parameter is refused, by hand and through the launcher alike:
    the graph's QoS is its topic table's."""
    return (f"parameter '{name}' is not accepted: the graph's QoS is its topic table's "
            f"(frictionga_ros/topics.py: RELIABLE lock-step streams, whose every sample the "
            f"lock-step and the recorder need; a best-effort or shallower one would lose "
            f"samples), not overridable")


#: rows that were renamed: old name -> the row that does its work now (a value given under
#: the old name is refused with the new one named; a bag's record of it is left out)
RENAMED = {"idle_timeout": "command_timeout"}


def unknown_message(*names: str) -> str:
    """What a refusal of names that are not parameters of the graph says: each name, the
    closest known names (or the row it was renamed to), where the list is."""
    hints = []
    for name in names:
        close = ([RENAMED[name] + " (its new name)"] if name in RENAMED else
                 difflib.get_close_matches(name, sorted(SPECS), n=3, cutoff=0.75))
        hints.append(f"'{name}'" + (f" (did you mean {', '.join(close)}?)" if close else ""))
    return (f"unknown parameter {', '.join(hints)}: not a parameter of the graph "
            f"('frictionga params' lists them)")


def run_from_nodes(node_params: dict[str, dict], base: dict, namespace: str = "/") -> dict:
    """The run's parameters from the parameter sets the nodes published (fully qualified
    node name -> its values): each row as the graph's node of ``namespace`` that takes it
    declared it (the plant's mu is the truth: only ``NAMESPACE/plant``'s set gives it, not
    that of a node of another name), ``base`` where no node sent it; validated."""
    merged = dict(base)
    ns = namespace.rstrip("/")
    for node in ("learner", "controller", "plant"):
        values = node_params.get(f"{ns}/{node}", {})
        merged.update({k: v for k, v in values.items() if k in SPECS and node in SPECS[k].takes})
    return validate(merged).as_dict()
