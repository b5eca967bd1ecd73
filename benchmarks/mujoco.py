"""The MuJoCo plant (docs/mujoco.md): its contact under the controller alone (case 1 without
compensation, 10 s) for several contact settings, under the paper's GA for several friction
references, and its speed against the native plant."""
from __future__ import annotations

import time

import numpy as np

from frictionga_ros.analysis import runner
from frictionga_ros.core import params
from frictionga_ros.core.controller import Controller
from frictionga_ros.core.registry import make_plant

VARIANTS = ((0.002, 0.002), (0.002, 0.2), (0.005, 0.5), (0.02, 1.0))


def contact(over: dict) -> str:
    p = params.load_case("case1", {"compensation": "none", "duration": 10.0, "engine": "mujoco",
                              "max_normal_force": 1e5, **over})
    plant, ctl = make_plant(p), Controller(p)
    fn, v, ft = (np.zeros(p.samples) for _ in range(3))
    for k in range(p.samples):
        m = plant.measure()
        cmd = ctl.command(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, 0.0)
        plant.step(cmd.tau1, cmd.tau2)
        fn[k], v[k], ft[k] = plant.f_n, plant.v, plant.f_t
    on = fn != 0.0
    sl = on & (np.abs(v) > 0.01)
    ratio = np.abs(ft[sl] + p.sigma * v[sl]) / (p.mu * np.abs(fn[sl]))
    lo, hi = np.percentile(fn[on], [1, 99])
    return (f"samples without contact {int((~on).sum())} of {p.samples}; f_n p1..p99 "
            f"{lo:.1f} .. {hi:.1f} N (min {fn.min():.1f}); sliding |f_t + sigma v| / (mu |f_n|) "
            f"median {np.median(ratio):.3f}, p5 {np.percentile(ratio, 5):.3f}")


def under_learning(tf: float) -> str:
    """Case 1 with the paper's GA (seed 0) on MuJoCo with friction time constant tf."""
    r = runner.run(params.load_case("case1", {"engine": "mujoco", "mujoco_timeconst_friction": tf}))
    tr, s = r.trace, r.summary()
    v, fn, ft = tr["v"], tr["f_n"], tr["f_t"]
    sl = (np.abs(v) >= 0.01) & (fn != 0.0)
    ratio = np.abs(ft[sl] + r.params["sigma"] * v[sl]) / (r.params["mu"] * np.abs(fn[sl]))
    fit = s["static_fit"]
    return (f"samples without contact {int((fn[1:] == 0.0).sum())}; friction / (mu |f_n|) "
            f"sliding p5/p25/p50 {np.percentile(ratio, 5):.2f}/{np.percentile(ratio, 25):.2f}/"
            f"{np.percentile(ratio, 50):.2f}; static fit mu* {fit['mu']:.3f} sigma* "
            f"{fit['sigma']:.2f} (rms {fit['rms']:.2f} N); delta_mu {s['delta_mu']:.4f}")


def main(args) -> int:
    checks()
    for tc, tf in VARIANTS:  # 4 MuJoCo steps a sample: the stiffest needs 2 at least
        print(f"mujoco_timeconst {tc}, mujoco_timeconst_friction {tf}, 4 steps a sample: "
              + contact({"mujoco_timeconst": tc, "mujoco_timeconst_friction": tf,
                         "mujoco_substeps": 4}))
    print("the default (0.02, 1.0), 1 step a sample: " + contact({}))
    # MuJoCo's own default: the friction reference as stiff as the normal one (0.02 s), in
    # both cones, at impratio 1 (MuJoCo's default) and 10 (ours)
    for cone in ("elliptic", "pyramidal"):
        for imp in (1.0, 10.0):
            for tf in (0.02, 1.0):
                print(f"cone {cone}, impratio {imp:g}, mujoco_timeconst_friction {tf}: "
                      + contact({"mujoco_cone": cone, "mujoco_impratio": imp,
                                 "mujoco_timeconst_friction": tf}))
    for tf in (0.02, 0.05, 0.1, 0.3, 1.0):
        print(f"case 1, the paper's GA, mujoco_timeconst_friction {tf}: " + under_learning(tf))
    for engine, over in (("native", {}), ("mujoco", {}), ("mujoco", {"mujoco_substeps": 4})):
        p = params.load_case("case1", {"engine": engine, **over})
        runner.run(p)
        best = min(_timed(p) for _ in range(args.repeat))
        print(f"case 1 in process, engine {engine} {over or ''}: best of {args.repeat} "
              f"{best:.3f} s ({p.samples / best:,.0f} samples/s)")
    floor()
    return 0


def floor(n: int = 20000) -> None:
    """Per sample: the native plant's compiled step (plant.advance) against the MuJoCo calls
    one sample of the MuJoCo plant needs (mj_forward at the end of the sample for the contact
    force after it, mj_forwardSkip from the actuation on with the new torque, mj_implicit),
    each timed through the mujoco bindings at the initial contact state (best of 5)."""
    import mujoco as mj
    from frictionga_ros.core import plant as native
    pn = make_plant(params.load_case("case1", {}))
    pm = make_plant(params.load_case("case1", {"engine": "mujoco"}))
    m, d = pm.model, pm.data
    state = np.empty(mj.mj_stateSize(m, pm._spec))
    mj.mj_getState(m, d, state, pm._spec)

    def best(call) -> float:
        out = []
        for _ in range(5):
            mj.mj_setState(m, d, state, pm._spec)
            mj.mj_forward(m, d)
            t0 = time.perf_counter()
            for _ in range(n):
                call()
            out.append((time.perf_counter() - t0) / n)
        return min(out) * 1e6

    adv = (pn.x1, pn.v, 0.0, 0.0, pn.dt, pn.substeps, 0.0, 0.0, 0.0, pn.arm)
    native.advance(*adv)
    t_native = best(lambda: native.advance(*adv))
    t_fwd = best(lambda: mj.mj_forward(m, d))
    t_skip = best(lambda: mj.mj_forwardSkip(m, d, int(mj.mjtStage.mjSTAGE_VEL), 1))
    t_impl = best(lambda: mj.mj_implicit(m, d))
    t_none = best(lambda: None)
    print(f"per sample (us, through Python, a bare call {t_none:.2f}): native plant.advance "
          f"{t_native:.2f}; MuJoCo mj_forward {t_fwd:.2f} + mj_forwardSkip {t_skip:.2f} + "
          f"mj_implicit {t_impl:.2f} = {t_fwd + t_skip + t_impl:.2f}")


def _timed(p) -> float:
    t0 = time.perf_counter()
    runner.run(p)
    return time.perf_counter() - t0


def checks() -> None:
    """The figures of docs/mujoco.md's table "What was measured" (the tests bound them)."""
    from frictionga_ros.core.registry import make_learner
    for engine in ("native", "mujoco"):
        r = runner.run(params.load_case("case1", {"engine": engine, "friction_model": "none",
                                             "compensation": "none", "duration": 10.0}))
        e = np.abs(r.trace["x1"] - r.trace["x1d"])
        f = np.abs(np.abs(r.trace["f_n"][1:]) - 10.0)
        s = runner.run(params.load_case("case1", {"engine": engine, "compensation": "none",
                                             "duration": 10.0})).summary()
        print(f"{engine}: no friction, no compensation, 10 s: max |x1 - x1d| "
              f"{e.max() * 1e3:.3f} mm (rms {np.sqrt(np.mean(e ** 2)) * 1e3:.3f}), |f_n| error "
              f"median {np.median(f):.3f} max {f.max():.3f} N; friction, no compensation: "
              f"max / rms {s['position_error_max'] * 1e3:.2f} / "
              f"{s['position_error_rms'] * 1e3:.2f} mm")
    for name in ("ga", "rls"):
        p = params.load_case("case1", {"engine": "mujoco", "learner": name})
        plant, ctl, learner = make_plant(p), Controller(p), make_learner(p)
        gap, off = [], 0
        for _ in range(p.samples):
            m = plant.measure()
            out = learner.step(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, m.f_n)
            cmd = ctl.command(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, out.u)
            plant.step(cmd.tau1, cmd.tau2)
            gap.append(plant.x2 - p.surface_x2)
            off += plant.f_n == 0.0
        print(f"mujoco, case 1 learning run, {name}: x2 - l from {min(gap) * 1e6:.0f} to "
              f"{max(gap) * 1e6:.0f} um; {off} of {p.samples} samples without contact")
