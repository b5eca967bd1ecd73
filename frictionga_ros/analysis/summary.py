"""summary.json: one schema for every way of running a case (in process, node graph, bag).

Keys: case, seed, mu, sigma (true), samples, generations ([{gen, mu, sigma, fitness}], the
best-fit individual of each generation), delta_mu, delta_sigma (Table IV: mean of
|best - true| over generations 41-50, i.e. the last ten), position_error_max/_rms
(|x1 - x1d| in m over samples 0..S), force_error_max/_rms (| |f_n| - |f_n^d| | in N over samples
1..S, the forces that follow a controller command), wall_s, params, static_fit ({mu, sigma,
rms, samples}: the best fit of eq 12 to the plant's true friction over the run),
delta_mu_fit, delta_sigma_fit (Table IV's deviation from that fit instead of the truth),
versions ({package: version} of what computed the run: :data:`frictionga_ros.bagfile.VERSIONED`), the tracking
measures of :func:`tracking` (``tracking``: {name: value}) and the final estimate with its
interval (:func:`estimate`).
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from ..bagfile import VERSIONED, versions  # noqa: F401 - part of the schema's API
from ..core import delay, uncertainty

TABLE_IV_GENERATIONS = 10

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


#: |v| below this (m/s) counts as stuck: the native plant's Karnopp band (stick_velocity)
STICK_V = 1e-4
#: how long after a reversal of x1d_dot its peak error is looked for, s
REVERSAL_WINDOW = 0.3


def _sign_changes(a: np.ndarray) -> int:
    """How often the sign of ``a`` changes, exact zeros skipped."""
    s = np.sign(a[np.isfinite(a)])
    s = s[s != 0.0]
    return int(np.count_nonzero(s[1:] != s[:-1]))


def tracking(params: dict[str, Any], x1, x1d, vd, v, u=None) -> dict[str, float]:
    """Tracking measures of a run (true values over samples 0..S; ``vd`` = x1d_dot, ``u`` the
    compensation applied over samples 0..S-1, nan where none), per phase: ``learn`` the
    samples 0..N*N_gen (eq 20), ``hold`` those after (nan for a run no longer than that):

    - position_rms_*, position_max_*: |x1 - x1d| in m;
    - reversals_*: sign changes of x1d_dot in the phase; reversal_peak_*: the largest |x1 - x1d|
      within REVERSAL_WINDOW s after any of them, m; stick_per_reversal_*: the time |v| is below
      STICK_V (stuck) in the phase per reversal in it, s;
    - v_sign_changes_hold against x1d_dot_sign_changes_hold (= reversals_hold): a limit cycle
      shows as more sign changes of v than of x1d_dot;
    - u_variation_hold: the total variation sum |u(k+1) - u(k)| of u while holding, N.
    """
    x1, x1d, vd, v = (np.asarray(a, dtype=float) for a in (x1, x1d, vd, v))
    e = np.abs(x1 - x1d)
    n = len(e)
    dt = float(params["dt"])
    learned = min(n - 1, int(params["population"]) * int(params["generations"]))
    phases = {"learn": slice(0, learned + 1), "hold": slice(learned + 1, n)}
    sd = np.sign(vd)
    rev = np.nonzero(sd[1:] * sd[:-1] < 0.0)[0] + 1  # the first sample of each new sign
    window = int(round(REVERSAL_WINDOW / dt))
    nan = math.nan
    out: dict[str, float] = {}
    for name, sl in phases.items():
        part = e[sl]
        lo, hi = sl.start, sl.stop
        mine = rev[(rev >= lo) & (rev < hi)]
        out[f"position_rms_{name}"] = float(np.sqrt(np.mean(part ** 2))) if part.size else nan
        out[f"position_max_{name}"] = float(part.max()) if part.size else nan
        out[f"reversals_{name}"] = int(mine.size)
        out[f"reversal_peak_{name}"] = (max(float(e[r:r + window + 1].max()) for r in mine)
                                        if mine.size else nan)
        stuck = int(np.count_nonzero(np.abs(v[sl]) < STICK_V))
        out[f"stick_per_reversal_{name}"] = stuck * dt / mine.size if mine.size else nan
    hold = phases["hold"]
    out["v_sign_changes_hold"] = _sign_changes(v[hold]) if v[hold].size else 0
    out["x1d_dot_sign_changes_hold"] = _sign_changes(vd[hold]) if vd[hold].size else 0
    if u is not None:
        uh = np.asarray(u, dtype=float)[hold]
        uh = uh[np.isfinite(uh)]
        out["u_variation_hold"] = float(np.abs(np.diff(uh)).sum()) if uh.size > 1 else nan
    else:
        out["u_variation_hold"] = nan
    return out


def summarize(params: dict[str, Any], generations: list[dict], x1: np.ndarray, x1d: np.ndarray,
              f_n: np.ndarray, wall_s: float, samples: int, v: np.ndarray | None = None,
              f_t: np.ndarray | None = None, made_by: dict | None = None,
              x1d_dot: np.ndarray | None = None, u: np.ndarray | None = None,
              delays: np.ndarray | None = None) -> dict[str, Any]:
    """The summary of a run from its true trajectory (arrays over samples 0..S); with the
    true v and f_t, the static fit of the plant's friction and the deviations from it.
    ``made_by``: the versions that computed the run (default: this environment's); with v and
    ``x1d_dot`` (and ``u``), the tracking measures; with ``delays`` (each command's loop delay
    in s, nan: it never arrived), the loop delay measures (core.delay.measures)."""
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
        "tracking": (tracking(params, x1, x1d, x1d_dot, v, u)
                     if v is not None and x1d_dot is not None else {}),
        "loop_delay": loop_delay(delays, samples, float(params["dt"])),
        "estimate": estimate(params, generations),
    }


def estimate(params: dict[str, Any], generations: list[dict]) -> dict[str, Any]:
    """summary.json's ``estimate``: the last window's (mu_e, sigma_e) with, where the learner
    states them (core/uncertainty.py), the standard errors se_mu, se_sigma, the intervals at
    ``level`` (interval_level) and whether each covers the true value ({} without windows)."""
    if not generations:
        return {}
    last = generations[-1]
    out: dict[str, Any] = {"window": last["gen"], "mu": last["mu"], "sigma": last["sigma"]}
    se_mu, se_sigma = last.get("se_mu", math.nan), last.get("se_sigma", math.nan)
    if not (math.isfinite(se_mu) and math.isfinite(se_sigma)):
        return out
    level = float(params.get("interval_level", 0.95))
    mu_i = list(uncertainty.interval(last["mu"], se_mu, level))
    sigma_i = list(uncertainty.interval(last["sigma"], se_sigma, level))
    out.update({"se_mu": se_mu, "se_sigma": se_sigma, "level": level, "mu_interval": mu_i,
                "sigma_interval": sigma_i,
                "covers": {"mu": bool(mu_i[0] <= params["mu"] <= mu_i[1]),
                           "sigma": bool(sigma_i[0] <= params["sigma"] <= sigma_i[1])}})
    return out


def loop_delay(delays, samples: int, dt: float) -> dict[str, Any]:
    """summary.json's ``loop_delay`` from each command's delay in s (nan: never arrived):
    commands, p50, p99, max, mean (s), held_samples, dropped (core.delay.measures); {} when
    the run's delays are not known."""
    if delays is None:
        return {}
    d = np.asarray(delays, dtype=float)[:samples]
    ns = np.where(np.isfinite(d), np.round(np.nan_to_num(d, nan=-1.0) * 1e9), -1).astype(np.int64)
    return delay.measures(ns, samples, dt)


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
            "delta_mu_fit": nan, "delta_sigma_fit": nan, "versions": versions(),
            "tracking": {}, "loop_delay": {}, "estimate": {}}


def describe(s: dict[str, Any]) -> str:
    """A few lines for a person."""
    lines = [f"case {s['case']}  seed {s['seed']}  true mu = {s['mu']}  sigma = {s['sigma']}  "
             f"({s['samples']} samples, {s['wall_s']:.2f} s wall)"]
    if s["generations"]:
        last = s["generations"][-1]
        fit = last["fitness"]
        est = f"mu_e = {last['mu']:.4f}  sigma_e = {last['sigma']:.4f}"
        lines.append(f"best of generation {last['gen']}: {est}  fitness = {fit:.4f}"
                     if fit == fit else f"estimate of window {last['gen']}: {est}")
        lines.append(f"Table IV deviation (last 10 generations): delta_mu = {s['delta_mu']:.4f}  "
                     f"delta_sigma = {s['delta_sigma']:.4f}")
        e = s.get("estimate") or {}
        if "mu_interval" in e:
            lines.append(f"{e['level'] * 100:g} % intervals: mu {e['mu_interval'][0]:.4f} .. "
                         f"{e['mu_interval'][1]:.4f}  sigma {e['sigma_interval'][0]:.4f} .. "
                         f"{e['sigma_interval'][1]:.4f}  (se {e['se_mu']:.2g}, "
                         f"{e['se_sigma']:.2g})")
    lines.append(f"position error |x1 - x1d|: max {s['position_error_max'] * 1e3:.3f} mm  "
                 f"rms {s['position_error_rms'] * 1e3:.3f} mm")
    lines.append(f"force error ||f_n| - f_n^d|: max {s['force_error_max']:.3f} N  "
                 f"rms {s['force_error_rms']:.3f} N")
    ld = s.get("loop_delay") or {}
    if ld.get("max"):
        lines.append(f"loop delay: p50 {ld['p50'] * 1e3:.2f} ms  p99 {ld['p99'] * 1e3:.2f} ms  "
                     f"max {ld['max'] * 1e3:.2f} ms ({ld['commands']} commands); "
                     f"{ld['held_samples']} samples with no new command, {ld['dropped']} dropped")
    tr = s.get("tracking") or {}
    if tr.get("reversals_hold"):
        lines.append(f"while holding: position rms {tr['position_rms_hold'] * 1e3:.3f} mm, max "
                     f"{tr['position_max_hold'] * 1e3:.3f} mm; reversal peak "
                     f"{tr['reversal_peak_hold'] * 1e3:.3f} mm; stuck "
                     f"{tr['stick_per_reversal_hold'] * 1e3:.0f} ms per reversal; v changed sign "
                     f"{tr['v_sign_changes_hold']} times (x1d_dot {tr['x1d_dot_sign_changes_hold']})")
    return "\n".join(lines)


def write(path: str | Path, s: dict[str, Any]) -> None:
    """summary.json, whole or not at all (written beside, then renamed): what a later run
    or a reader trusts as a finished report. Write it after everything else of a run."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_text(json.dumps(s, indent=2, allow_nan=True) + "\n")
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
