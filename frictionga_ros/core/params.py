"""The one parameter table of the project.

Every parameter a node declares, every ``frictionga sim --set NAME=VALUE`` and every key of a
case file in ``config/`` is a row of :data:`SPECS`. The case files are ROS 2 parameter files
(``/**: ros__parameters: ...``) so that the same file serves ``--ros-args --params-file`` and
the ROS-free core. Defaults follow Tables I-III of the paper and docs/paper.md.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass, fields, make_dataclass
from pathlib import Path
from typing import Any

import yaml

PACKAGE = "frictionga_ros"


class ParameterError(ValueError):
    """A parameter value, name or case file that the project does not accept."""


@dataclass(frozen=True)
class Spec:
    name: str
    default: Any
    description: str
    lo: float | None = None  # inclusive bounds for numbers
    hi: float | None = None
    choices: tuple[str, ...] = ()
    lo_open: bool = False  # lo itself excluded (dt > 0)
    takes: tuple[str, ...] = ()  # the nodes that declare it (see NODES)
    node_only: bool = False  # a node's own (wall-clock timeouts, paths), not of the run

    @property
    def kind(self) -> type:
        return type(self.default)

    def accepts(self) -> str:
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.kind is bool:
            return "true or false"
        if self.kind is str:
            return "a string"
        kind = "an integer" if self.kind is int else "a number"
        if self.lo is None and self.hi is None:
            return kind
        lo = "-inf" if self.lo is None else repr(self.lo)
        hi = "inf" if self.hi is None else repr(self.hi)
        return f"{kind} in {'(' if self.lo_open else '['}{lo}, {hi}]"

    def check(self, value: Any) -> Any:
        """Return ``value`` converted to this parameter's type, or raise ParameterError."""
        kind = self.kind
        bad = ParameterError(f"parameter '{self.name}' = {value!r} is not accepted: "
                             f"it takes {self.accepts()}")
        if kind is bool:
            if isinstance(value, bool):
                return value
            if isinstance(value, str) and value.lower() in ("true", "false"):
                return value.lower() == "true"
            raise bad
        if kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise bad
            return value
        if isinstance(value, bool):
            raise bad
        try:
            if kind is int:
                if isinstance(value, float) and not value.is_integer():
                    raise bad
                value = int(value)
            else:
                value = float(value)
        except (TypeError, ValueError):
            raise bad from None
        if kind is float and not math.isfinite(value):
            raise bad
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            raise bad
        if self.hi is not None and value > self.hi:
            raise bad
        return value


FRICTION_MODELS = ("none", "coulomb_viscous", "stribeck", "position_dependent", "lugre")
COMPENSATIONS = ("learner", "none")
LEARNERS = ("ga", "ga_regression", "rls", "adaptive", "rls_extended", "dob", "rls_dob")
LAWS = ("measured", "desired", "blend", "smooth")  # core/compensation.py
SELECTIONS = ("tournament", "roulette")
INDEXINGS = ("paper", "held")
ENGINES = ("native", "mujoco")
MUJOCO_FRICTION = ("coulomb_viscous", "none")  # what the MuJoCo plant can apply

NODES = ("plant", "controller", "learner", "recorder", "player")
MAX_SAMPLES = 10_000_000  # samples of one run (5.6 h at 2 ms; its trace about 1 GB)
P_, C_, L_ = ("plant",), ("controller",), ("learner",)
CL = ("controller", "learner")
PCL = ("plant", "controller", "learner")
ALL = PCL + ("recorder",)
_S = Spec
SPECS: dict[str, Spec] = {s.name: s for s in [
    # the run
    _S("case", "case1", "name of the case this parameter set describes", takes=ALL),
    _S("seed", 0, "seed of every random generator of the run (GA, measurement noise)", 0, 2**31 - 1,
       takes=("plant", "learner", "recorder")),
    _S("dt", 0.002, "sample time Delta t in s (Table II); stamps name samples in whole "
       "nanoseconds, so at least 1 us", 1e-6, 0.1, takes=ALL),
    _S("duration", 0.0, "simulated run length in s; 0 = the learning period N*N_gen*dt (eq 20)",
       0.0, 3600.0, takes=ALL),
    # the manipulator, Table I, III (group robot)
    _S("l1", 0.5, "length of link 1 in m (Table I)", 0.0, 10.0, lo_open=True, takes=PCL),
    _S("l2", 0.4, "length of link 2 in m (Table I)", 0.0, 10.0, lo_open=True, takes=PCL),
    _S("m1", 3.0, "point mass at the distal end of link 1 in kg (Table I)", 0.0, 1000.0,
       lo_open=True, takes=PCL),
    _S("m2", 2.0, "point mass at the distal end of link 2 in kg (Table I)", 0.0, 1000.0,
       lo_open=True, takes=PCL),
    _S("gravity", 9.81, "gravity in m/s^2 along -x2; 0 for a horizontal plane", 0.0, 100.0,
       takes=PCL),
    _S("surface_x2", 0.7, "position l of the rigid surface x2 = l in m (Table III)", 0.0, 20.0,
       lo_open=True, takes=PCL),
    _S("q2_initial", -math.pi / 3, "initial elbow angle q2 in rad (Table III); q1 follows from "
       "the contact", -math.pi, 0.0, lo_open=True, takes=P_),
    # the task, eqs 23-24
    _S("x1d_amplitude", 0.346, "amplitude A of x1d = -A cos(omega t) in m (eq 23)", 0.0, 10.0,
       takes=CL),
    _S("x1d_omega", 0.5, "angular frequency omega of x1d in rad/s (eq 23)", 0.0, 100.0, takes=CL),
    _S("f_n_desired", 10.0, "desired normal force |f_n^d| in N pressed onto the surface (eq 24)",
       0.0, 1000.0, takes=CL),
    # the true friction of the plant, section 3.1
    _S("friction_model", "coulomb_viscous", "friction of the plant's surface (section 3.1; "
       "lugre: the dynamic LuGre model, with its own parameters lugre_*, load-independent)",
       choices=FRICTION_MODELS, takes=P_),
    _S("mu", 0.5, "true Coulomb coefficient mu (eq 12), dimensionless", 0.0, 10.0, takes=P_),
    _S("sigma", 2.0, "true viscous coefficient sigma (eq 12) in N s/m", 0.0, 100.0, takes=P_),
    _S("stribeck_c1", 1.0, "Stribeck amplitude c1 in N (eq 13)", 0.0, 100.0, takes=P_),
    _S("stribeck_c2", 0.01, "Stribeck velocity c2 in m/s (eq 13)", 0.0, 10.0, lo_open=True,
       takes=P_),
    _S("stribeck_c3", 1.0, "Stribeck exponent c3 (eq 13)", 0.0, 10.0, lo_open=True, takes=P_),
    _S("position_variation", 0.05, "relative amplitude of the sinusoidal variation of mu and sigma "
       "with x1 (case 5)", 0.0, 1.0, takes=P_),
    _S("position_wavelength", 0.1, "wavelength in m along x1 of that variation (case 5)", 0.0, 100.0,
       lo_open=True, takes=P_),
    # LuGre (Canudas de Wit, Olsson, Astrom & Lischinsky 1995, IEEE TAC 40(3) 419-425): the
    # bristle state z, dz/dt = v - sigma0 |v| z / g(v), g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2),
    # f = sigma0 z + sigma1 dz/dt + sigma2 v. sigma0, sigma1, vs and Fs/Fc = 1.5 are that
    # paper's values; Fc = 5 N and sigma2 = 2 N s/m are case 1's mu |f_n^d| and sigma
    _S("lugre_sigma0", 1e5, "LuGre: bristle stiffness sigma0 in N/m (Canudas de Wit et al. 1995)",
       0.0, 1e9, lo_open=True, takes=P_),
    _S("lugre_sigma1", 316.2, "LuGre: bristle damping sigma1 in N s/m (sqrt(sigma0), ibid.)",
       0.0, 1e6, takes=P_),
    _S("lugre_sigma2", 2.0, "LuGre: viscous coefficient sigma2 in N s/m (case 1's sigma)", 0.0,
       1000.0, takes=P_),
    _S("lugre_fc", 5.0, "LuGre: Coulomb level Fc in N (case 1's mu |f_n^d| = 0.5 x 10 N)", 0.0,
       1e4, lo_open=True, takes=P_),
    _S("lugre_fs", 7.5, "LuGre: static (stiction) level Fs in N (1.5 Fc, ibid.)", 0.0, 1e4,
       lo_open=True, takes=P_),
    _S("lugre_vs", 0.001, "LuGre: Stribeck velocity vs in m/s (ibid.)", 0.0, 10.0, lo_open=True,
       takes=P_),
    _S("f_max_ratio", 1.0, "static friction limit f_max = f_max_ratio * mu * |f_n| (eq 10)", 0.0,
       10.0, takes=P_),
    _S("stick_velocity", 1e-4, "half width in m/s of the Karnopp stick band around v = 0", 0.0, 1.0,
       lo_open=True, takes=P_),
    # the plant's integrator and sensors
    _S("engine", "native", "the plant's simulator: native (the constrained dynamics, RK4) or "
       "mujoco (MuJoCo's arm pressing on a plane through its contact model: "
       "core/mujoco_plant.py)", choices=ENGINES, takes=P_),
    _S("substeps", 4, "engine native: RK4 steps per sample in the plant; the torque is held "
       "over the sample", 1, 1000, takes=P_),
    _S("mujoco_cone", "elliptic", "engine mujoco: the friction cone (elliptic: Coulomb's; "
       "pyramidal: its facets)", choices=("elliptic", "pyramidal"), takes=P_),
    _S("mujoco_impratio", 10.0, "engine mujoco: impratio, the friction constraint's stiffness "
       "relative to the normal one (higher: less creep while sticking)", 1.0, 1000.0,
       takes=P_),
    _S("mujoco_timeconst", 0.02, "engine mujoco: the contact's solref time constant in s "
       "(critically damped; MuJoCo's default; at least 2 MuJoCo steps)", 0.0, 1.0,
       lo_open=True, takes=P_),
    _S("mujoco_timeconst_friction", 1.0, "engine mujoco: solreffriction's time constant in s, "
       "the friction dimensions' own (elliptic cone): stiffer friction references make the "
       "sliding contact hop (docs/mujoco.md)", 0.0, 10.0, lo_open=True, takes=P_),
    _S("mujoco_substeps", 1, "engine mujoco: MuJoCo steps of dt / mujoco_substeps per sample, "
       "the torque held (1: one 2 ms step, the contact measured as with 4: docs/mujoco.md)",
       1, 1000, takes=P_),
    _S("noise_x1", 0.0, "measurement noise amplitude on x1 (uniform, zero mean; case 2: 0.001)",
       0.0, 1.0, takes=P_),
    _S("noise_x1dot", 0.0, "measurement noise amplitude on x1dot (case 2: 0.005)", 0.0, 1.0,
       takes=P_),
    _S("noise_f_n", 0.0, "measurement noise amplitude on f_n (case 2: 0.001)", 0.0, 1.0, takes=P_),
    _S("noise_relative", True, "noise amplitudes are relative to the measured value (else in m, "
       "m/s, N)", takes=P_),
    _S("max_normal_force", 200.0, "the plant stops the run when |f_n| exceeds this, in N", 0.0,
       1e6, lo_open=True, takes=P_),
    _S("max_torque", 1000.0, "the plant's own joint torque limit in N m: a command beyond it "
       "stops the run (safety stop), whatever the controller's torque_limit", 0.0, 1e6,
       lo_open=True, takes=P_),
    _S("max_speed", 10.0, "the plant stops the run when the end effector slides faster than this, "
       "in m/s, or leaves the arm's reach", 0.0, 1e3, lo_open=True, takes=P_),
    # the inner loop, eqs 6-7, Table II
    _S("g_v", 50.0, "velocity gain g_v in 1/s (eqs 6-7, Table II)", 0.0, 1e4, lo_open=True,
       takes=CL),
    _S("g_e", 50.0, "position gain g_e in 1/s^2 (eqs 6-7, Table II)", 0.0, 1e4, lo_open=True,
       takes=CL),
    _S("h_error", 0.0, "relative error on H in the controller's model (case 4: 0.01)", -1.0, 1.0,
       takes=C_),
    _S("torque_limit", 500.0, "joint torque saturation of the controller in N m", 0.0, 1e6,
       lo_open=True, takes=C_),
    # the outer loop, section 3.2, Table II
    _S("compensation", "learner", "source of u: the learner chosen by 'learner', or none "
       "(u = 0); 'ga' is read as 'learner' (bags and files of version 0.1)",
       choices=COMPENSATIONS, takes=("learner", "recorder")),
    _S("learner", "ga", "the friction learner: ga (the paper's, section 3.2), ga_regression (a "
       "GA judged by the friction residual over all recorded samples), rls (recursive least "
       "squares), adaptive (Lyapunov adaptive law), rls_extended (rls over eq 12 plus a "
       "Stribeck term and position harmonics), dob (a disturbance observer on the "
       "friction residual of eq 14, model-free), rls_dob (rls's static model with that "
       "observer on what it lacks)", choices=LEARNERS, takes=L_),
    # the law that turns an estimate into u (core/compensation.py); the learner applies it,
    # the controller too when it runs degraded on the last estimate
    _S("compensation_law", "measured", "how u is built from (mu_e, sigma_e): measured (the "
       "paper's, sgn and viscous term of the measured x1dot), desired (of x1d_dot, eq 23), "
       "blend (of (1 - beta) x1dot + beta x1d_dot, beta = compensation_blend), smooth (the "
       "blend's velocity with tanh(v / compensation_smoothing) for sgn)", choices=LAWS,
       takes=CL),
    _S("compensation_blend", 0.5, "blend, smooth: beta of the compensation velocity "
       "(1 - beta) x1dot + beta x1d_dot; 0 measured, 1 desired", 0.0, 1.0, takes=CL),
    _S("compensation_smoothing", 0.005, "smooth: v_eps in m/s of tanh(v / v_eps) in place of "
       "sgn(v)", 0.0, 10.0, lo_open=True, takes=CL),
    _S("compensation_cap", 0.0, "the largest |u| applied, in N (0: no cap)", 0.0, 1e4,
       takes=CL),
    _S("compensation_slew", 0.0, "the largest change of u per second, in N/s (0: no limit)",
       0.0, 1e9, takes=CL),
    _S("population", 100, "population size N (Table II)", 2, 100000, takes=ALL),
    _S("generations", 50, "number of generations N_gen (Table II)", 1, 100000, takes=ALL),
    _S("crossover_probability", 0.98, "single-point crossover probability (Table II)", 0.0, 1.0,
       takes=L_),
    _S("mutation_probability", 0.002, "bitwise mutation probability (Table II)", 0.0, 1.0,
       takes=L_),
    _S("bits_mu", 12, "N_mu, bits coding mu_e", 1, 30, takes=L_),
    _S("bits_sigma", 12, "N_sigma, bits coding sigma_e", 1, 30, takes=L_),
    _S("mu_min", 0.0, "lower bound of mu_e in the search box Omega", 0.0, 100.0, takes=L_),
    _S("mu_max", 3.0, "upper bound of mu_e in Omega", 0.0, 100.0, takes=L_),
    _S("sigma_min", 0.0, "lower bound of sigma_e in Omega, N s/m", 0.0, 1000.0, takes=L_),
    _S("sigma_max", 3.0, "upper bound of sigma_e in Omega, N s/m", 0.0, 1000.0, takes=L_),
    _S("elitism", False, "copy the best individual of each generation into the next",
       takes=L_),
    _S("delta1", 1.0, "fitness scale delta_1 of E_t in N (eq 19)", 0.0, 1e6, lo_open=True,
       takes=L_),
    _S("delta2", 0.01, "fitness scale delta_2 of E_n in N (eq 19)", 0.0, 1e6, lo_open=True,
       takes=L_),
    _S("fitness_indexing", "paper", "time index of the errors in E_t (eq 17): paper (k+1) or held "
       "(k, consistent with the held torque)", choices=INDEXINGS, takes=L_),
    # the learners beside the paper's GA (docs/learners.md)
    _S("regression_v_min", 0.01, "rls, ga_regression: samples whose measured |x1dot| at either "
       "end is below this (m/s), or whose velocity changes sign, are left out of the friction "
       "regression (stick, breakaway)", 0.0, 10.0, takes=L_),
    _S("rls_forgetting", 1.0, "rls: forgetting factor lambda per regression sample (1: none)",
       0.5, 1.0, takes=L_),
    _S("rls_p0", 100.0, "rls: initial covariance P(0) = p0 I of the estimate (mu_e, sigma_e)",
       0.0, 1e12, lo_open=True, takes=L_),
    _S("rga_selection", "tournament", "ga_regression: selection of parents, tournament (of two) "
       "or roulette (fitness-proportional, as the paper's GA)", choices=SELECTIONS,
       takes=L_),
    _S("rga_mutation_probability", 0.05, "ga_regression: bitwise mutation probability (the "
       "paper's 0.002 lets the population collapse early on the valley of the residual)",
       0.0, 1.0, takes=L_),
    _S("rga_elitism", True, "ga_regression: copy the best individual into the next generation",
       takes=L_),
    _S("extended_stribeck_velocity", 0.01, "rls_extended: v_s in m/s of its Stribeck term "
       "s exp(-(v/v_s)^2)", 0.0, 10.0, lo_open=True, takes=L_),
    _S("extended_wavelength", 0.1, "rls_extended: wavelength in m along x1 of its position "
       "harmonics", 0.0, 100.0, lo_open=True, takes=L_),
    _S("observer_cutoff", 50.0, "dob, rls_dob: bandwidth f_c in Hz of the observer's Q filter "
       "(first order, alpha = 1 - exp(-2 pi f_c dt))", 0.0, 250.0, lo_open=True, takes=L_),
    _S("adaptive_lambda", 5.0, "adaptive: lambda in 1/s of the tracking error s = edot + lambda e "
       "(below g_v, so the error dynamics stay strictly positive real)", 0.0, 1e4,
       lo_open=True, takes=L_),
    _S("adaptive_gamma_mu", 5.0, "adaptive: adaptation gain Gamma of mu_e, in 1/(N m)",
       0.0, 1e9, takes=L_),
    _S("adaptive_gamma_sigma", 5e4, "adaptive: adaptation gain Gamma of sigma_e, in s/(m^2 kg)",
       0.0, 1e9, takes=L_),
    # a node's own: wall-clock timeouts, paths, pacing (not parameters of the run)
    _S("startup_timeout", 30.0, "wall seconds a node waits for its peers at start (the plant: "
       "also for the nodes of wait_for) before it gives up", 0.1, 3600.0, takes=ALL + ("player",),
       node_only=True),
    _S("command_timeout", 5.0, "wall seconds a lock-step node waits for the next message of its "
       "peers before it gives up (not 2: when a reliable subscriber dies, a killed recorder say, "
       "Fast DDS was seen here to hold the publisher for about 2.5 s)", 0.01, 3600.0, takes=PCL,
       node_only=True),
    _S("real_time_factor", 0.0, "plant: 0 as fast as the graph can; 1.0 samples paced to the wall "
       "clock at 1/dt", 0.0, 100.0, takes=P_, node_only=True),
    _S("wait_for", "learner,controller", "the nodes of the graph the run waits for: the plant for "
       "their ready announcements before sample 0; with 'recorder' in it, the learner and the "
       "controller also wait until the recorder subscribes each of their topics (a writer that "
       "has not matched its reader yet would lose the first samples)", takes=PCL,
       node_only=True),
    _S("progress_period", 60.0, "plant: simulated seconds between progress lines in the log",
       0.01, 1e6, takes=P_, node_only=True),
    _S("compensation_timeout", 0.5, "controller: wall seconds to wait for u(k) from the learner, "
       "from when the learner's inputs for k are in, before running degraded on its last "
       "best-fit estimate", 0.001, 3600.0, takes=C_,
       node_only=True),
    _S("path", "", "recorder: bag folder to create; empty: bags/<case>_<date-time>",
       takes=("recorder",), node_only=True),
    _S("idle_timeout", 5.0, "recorder: wall seconds without any message, once the run has begun, "
       "after which the recording is closed as incomplete", 0.01, 3600.0, takes=("recorder",),
       node_only=True),
    _S("bag", "", "player: the rosbag2 folder to play", takes=("player",), node_only=True),
    _S("rate", 1.0, "player: playback speed relative to the recorded simulated time; 0: as fast "
       "as possible", 0.0, 1000.0, takes=("player",), node_only=True),
    _S("topics", "", "player: comma-separated topics to play; empty: every topic of the graph",
       takes=("player",), node_only=True),
    _S("start_offset", 0.0, "player: recorded seconds to skip from the bag's start (ros2 bag "
       "play --start-offset)", 0.0, 1e6, takes=("player",), node_only=True),
    _S("loop", False, "player: play the bag again from start_offset when it ends, until "
       "stopped (ros2 bag play --loop); the played clock restarts with it", takes=("player",),
       node_only=True),
    _S("wait_for_subscribers", 0, "player: subscribers of the first played topic to wait for "
       "before playing", 0, 100, takes=("player",), node_only=True),
    _S("wait_for_all_topics", False, "player: wait for wait_for_subscribers subscribers of "
       "every played topic, not only the first (to re-record a playback)",
       takes=("player",), node_only=True),
]}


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


def read_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """The sections of a ROS 2 parameter file: ``{"/**": {...}, "plant": {...}, ...}``, each
    section's ``ros__parameters``. Node keys may be written ``plant`` or ``/plant``."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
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


def unknown_message(*names: str) -> str:
    """What a refusal of names that are not parameters of the graph says: each name, the
    closest known names, where the list is."""
    import difflib
    hints = []
    for name in names:
        close = difflib.get_close_matches(name, sorted(SPECS), n=3, cutoff=0.75)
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
