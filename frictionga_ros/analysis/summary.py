"""summary.json: one schema for every way of running a case (in process, node graph, bag).

Keys: case, seed, mu, sigma (true), samples, generations ([{gen, mu, sigma, fitness}], the
best-fit individual of each generation), delta_mu, delta_sigma (Table IV: mean of
|best - true| over generations 41-50, i.e. the last ten), position_error_max/_rms
(|x1 - x1d| in m over samples 0..S), force_error_max/_rms (| |f_n| - |f_n^d| | in N over samples
1..S, the forces that follow a controller command), wall_s, params, static_fit ({mu, sigma,
rms, samples}: the best fit of eq 12 to the plant's true friction over the run),
delta_mu_fit, delta_sigma_fit (Table IV's deviation from that fit instead of the truth) and
versions ({package: version} of what computed the run: :data:`VERSIONED`).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

TABLE_IV_GENERATIONS = 10

#: the packages whose versions a summary records: what its numbers depend on
VERSIONED = ("frictionga_ros", "numpy", "numba", "llvmlite", "mujoco", "rclpy")


def versions() -> dict[str, str]:
    """{package: installed version} of :data:`VERSIONED` in this environment ("" if absent;
    rclpy from its PyPI wheel ros-jazzy-rclpy or a ROS install's rclpy)."""
    from importlib import metadata
    out = {}
    for name in VERSIONED:
        found = ""
        for dist in ((name, "ros-jazzy-rclpy") if name == "rclpy" else (name,)):
            try:
                found = metadata.version(dist)
                break
            except metadata.PackageNotFoundError:
                continue
        out[name] = found
    return out


def deviation(history: Iterable[dict], true_mu: float, true_sigma: float) -> tuple[float, float]:
    """(Delta mu, Delta sigma) of Table IV over the last ten generations (41-50 of 50)."""
    last = list(history)[-TABLE_IV_GENERATIONS:]
    if not last:
        return math.nan, math.nan
    return (float(np.mean([abs(g["mu"] - true_mu) for g in last])),
            float(np.mean([abs(g["sigma"] - true_sigma) for g in last])))


#: sliding samples for the static fit: |v| at least this (m/s); slower ones are stick,
#: breakaway and reversals, which eq 12 does not describe
FIT_V_MIN = 0.01


def static_fit(v, f_n, f_t, v_min: float = FIT_V_MIN) -> dict[str, float]:
    """The best static fit of the paper's friction model (eq 12) to the plant's true friction
    over a run: least squares (mu*, sigma*) of -f_t sgn(v) = mu |f_n| + sigma |v| over the
    samples sliding at |v| >= v_min (arrays over samples 0..S, true values), with the rms
    residual in N and the number of samples. On the native plant with coulomb_viscous it is
    the true (mu, sigma); for any other friction it is what a static learner can at best
    find, so learned estimates are compared with it ("delta_mu_fit", "delta_sigma_fit")."""
    v, f_n, f_t = (np.asarray(a, dtype=float) for a in (v, f_n, f_t))
    m = (np.abs(v) >= v_min) & np.isfinite(v) & np.isfinite(f_n) & np.isfinite(f_t)
    nan = math.nan
    if m.sum() < 2:
        return {"mu": nan, "sigma": nan, "rms": nan, "samples": int(m.sum())}
    a = np.column_stack([np.abs(f_n[m]), np.abs(v[m])])
    y = -f_t[m] * np.sign(v[m])
    sol, *_ = np.linalg.lstsq(a, y, rcond=None)
    res = y - a @ sol
    return {"mu": float(sol[0]), "sigma": float(sol[1]),
            "rms": float(np.sqrt(np.mean(res ** 2))), "samples": int(m.sum())}


def summarize(params: dict[str, Any], generations: list[dict], x1: np.ndarray, x1d: np.ndarray,
              f_n: np.ndarray, wall_s: float, samples: int, v: np.ndarray | None = None,
              f_t: np.ndarray | None = None, made_by: dict | None = None) -> dict[str, Any]:
    """The summary of a run from its true trajectory (arrays over samples 0..S); with the
    true v and f_t, the static fit of the plant's friction and the deviations from it.
    ``made_by``: the versions that computed the run (default: this environment's)."""
    pos = np.abs(np.asarray(x1) - np.asarray(x1d))
    force = np.abs(np.abs(np.asarray(f_n)[1:]) - params["f_n_desired"])
    d_mu, d_sigma = deviation(generations, params["mu"], params["sigma"])
    fit = (static_fit(v, f_n, f_t) if v is not None and f_t is not None else
           {"mu": math.nan, "sigma": math.nan, "rms": math.nan, "samples": 0})
    f_mu, f_sigma = deviation(generations, fit["mu"], fit["sigma"])
    return {
        "case": params["case"], "seed": params["seed"], "mu": params["mu"],
        "sigma": params["sigma"], "samples": int(samples), "generations": generations,
        "delta_mu": d_mu, "delta_sigma": d_sigma,
        "position_error_max": float(pos.max()), "position_error_rms": float(np.sqrt(np.mean(pos ** 2))),
        "force_error_max": float(force.max()) if force.size else math.nan,
        "force_error_rms": float(np.sqrt(np.mean(force ** 2))) if force.size else math.nan,
        "wall_s": float(wall_s), "params": params,
        "static_fit": fit, "delta_mu_fit": f_mu, "delta_sigma_fit": f_sigma,
        "versions": dict(made_by) if made_by is not None else versions(),
    }


def stopped(params: dict[str, Any], sample: int, why: str, wall_s: float) -> dict[str, Any]:
    """The summary of a run that a safety stop ended at ``sample``: its metrics NaN (a sweep
    records it and goes on), ``stopped`` and ``stop_reason`` saying where and why."""
    nan = math.nan
    return {"case": params["case"], "seed": params["seed"], "mu": params["mu"],
            "sigma": params["sigma"], "samples": int(sample), "generations": [],
            "delta_mu": nan, "delta_sigma": nan, "position_error_max": nan,
            "position_error_rms": nan, "force_error_max": nan, "force_error_rms": nan,
            "wall_s": float(wall_s), "params": params, "stopped": int(sample),
            "stop_reason": why, "static_fit": {"mu": nan, "sigma": nan, "rms": nan,
                                               "samples": 0},
            "delta_mu_fit": nan, "delta_sigma_fit": nan, "versions": versions()}


def describe(s: dict[str, Any]) -> str:
    """A few lines for a person."""
    lines = [f"case {s['case']}  seed {s['seed']}  true mu = {s['mu']}  sigma = {s['sigma']}  "
             f"({s['samples']} samples, {s['wall_s']:.2f} s wall)"]
    if s["generations"]:
        last = s["generations"][-1]
        lines.append(f"best of generation {last['gen']}: mu_e = {last['mu']:.4f}  "
                     f"sigma_e = {last['sigma']:.4f}  fitness = {last['fitness']:.4f}")
        lines.append(f"Table IV deviation (last 10 generations): delta_mu = {s['delta_mu']:.4f}  "
                     f"delta_sigma = {s['delta_sigma']:.4f}")
    lines.append(f"position error |x1 - x1d|: max {s['position_error_max'] * 1e3:.3f} mm  "
                 f"rms {s['position_error_rms'] * 1e3:.3f} mm")
    lines.append(f"force error ||f_n| - f_n^d|: max {s['force_error_max']:.3f} N  "
                 f"rms {s['force_error_rms']:.3f} N")
    return "\n".join(lines)


def write(path: str | Path, s: dict[str, Any]) -> None:
    Path(path).write_text(json.dumps(s, indent=2, allow_nan=True) + "\n")
