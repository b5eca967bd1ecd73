"""``frictionga results RUNDIR --out docs/results.md``: the paper's claims beside what was
measured, generated from the outputs of scripts/reproduce.sh (never typed by hand).

RUNDIR holds one run_case.sh output folder per case (summary.json, figures/) and
table_iv/<variant>/table_iv.json from ``frictionga sweep table-iv`` for the variants below.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from ..core import params
from . import compare, compare_pages, delay_compare, noise_compare, plants_compare
from .paper import PAPER_TABLE_IV

CASES = [
    ("no_compensation", "Fig. 5: without compensation, considerable deviation from the position "
                        "command and force chattering at velocity reversals."),
    ("case1", "Best-fit values converge to mu = 0.5, sigma = 2.0 after about three generations; "
              "learning cycle about 0.6 s; normal force oscillates around 10 N with small "
              "amplitude during learning (Figs 6-7)."),
    ("case2", "Noise up to 0.1 %, 0.5 %, 0.1 % on x1, x1dot, f_n: still learns (Fig. 8); at 1 % "
              "on f_n sigma fails but mu is still found."),
    ("case3", "Stribeck disturbance: sigma loses its way near zero velocity (generations 1-5, "
              "25-35) but both coefficients are learned exactly later (Fig. 9)."),
    ("case4", "1 % error on H: the final values are still correct (Fig. 10)."),
    ("case5", "Position-dependent friction: mu learned correctly, sigma totally lost (Fig. 11)."),
]
VARIANTS = [("paper_noelite", "paper", False), ("held_noelite", "held", False),
            ("paper_elite", "paper", True), ("held_elite", "held", True)]


def _fmt(x, nd=3):
    return "-" if x is None or (isinstance(x, float) and np.isnan(x)) else f"{x:.{nd}f}"


def _case_row(name: str, s: dict) -> str:
    g = s["generations"]
    last = g[-1] if g else None
    best = f"{last['mu']:.4f} / {last['sigma']:.3f}" if last else "-"
    conv = "-"
    if g:  # first generation from which every best-fit mu stays within 2 % of the true mu
        ok = [abs(x["mu"] - s["mu"]) <= 0.02 * s["mu"] for x in g]
        conv = next((str(i + 1) for i in range(len(ok)) if all(ok[i:])), "never")
    return (f"| {name} | {best} | {_fmt(s['delta_mu'])} | {_fmt(s['delta_sigma'])} | {conv} | "
            f"{s['position_error_max'] * 1e3:.1f} / {s['position_error_rms'] * 1e3:.1f} | "
            f"{s['force_error_max']:.2f} / {s['force_error_rms']:.2f} |")


def _table_iv_stats(path: Path) -> dict:
    rows = json.loads(path.read_text())["rows"]
    runs = [r for row in rows for r in row["runs"]]
    dm = np.array([r["delta_mu"] for r in runs])
    ds = np.array([r["delta_sigma"] for r in runs])
    return {"n": len(runs), "mu_ok": int((dm < 5e-4).sum()), "mu_2pct": int(
        sum(r["delta_mu"] <= 0.02 * row["mu"] for row in rows for r in row["runs"])),
        "dm_med": float(np.median(dm)), "dm_max": float(dm.max()),
        "ds_med": float(np.median(ds)), "ds_max": float(ds.max()),
        "ds_rel_med": float(np.median([r["delta_sigma"] / row["sigma"] for row in rows
                                       for r in row["runs"]]))}


def evidence_figures(out: Path) -> list[Path]:
    """Why sigma is poorly determined: the fitness over Omega at a few speeds (eq 19 with the
    ideal E_t = |u + f_t|, E_n = 0), and measured fitness against compensation error."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import runner
    p = params.load_case("case1")
    mu_e, sigma_e = np.meshgrid(np.linspace(0, 3, 301), np.linspace(0, 3, 301))
    f_n = p.f_n_desired
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), sharey=True)
    for ax, v in zip(axes, (0.02, 0.1, 0.173)):
        e_t = np.abs(mu_e * f_n + sigma_e * v - (p.mu * f_n + p.sigma * v))
        im = ax.pcolormesh(mu_e, sigma_e, np.exp(-e_t / p.delta1), vmin=0, vmax=1,
                           shading="auto", cmap="viridis")
        ax.plot(p.mu, p.sigma, "r+", ms=12, mew=2, label="true (mu, sigma)")
        ax.set_title(f"v = {v} m/s")
        ax.set_xlabel("mu_e")
        ax.set_xlim(0.3, 0.7)
    axes[0].set_ylabel("sigma_e [N s/m]")
    axes[0].legend(loc="upper right")
    fig.colorbar(im, ax=axes, label="fitness exp(-E_t/delta1), E_n = 0")
    fig.suptitle("Fitness over the search box near the true value, |f_n| = 10 N: a valley "
                 "along mu_e |f_n| + sigma_e |v| = const", y=1.04)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "fitness_landscape.png"]
    fig.savefig(paths[0], dpi=100, bbox_inches="tight")
    plt.close(fig)

    r = runner.run(p)
    tr = r.trace
    n = p.samples
    comp_err = np.abs(tr["u"][:n] + tr["f_t"][1:n + 1])  # |u(k) + f_t| over sample k
    fit = tr["fitness"][1:n + 1]
    e_n = np.abs(np.abs(tr["f_n_measured"][1:n + 1]) - p.f_n_desired)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    sc = ax.scatter(comp_err, fit, c=np.minimum(e_n, 0.05), s=4, cmap="plasma")
    ax.set_xscale("log")
    ax.set_xlabel("true compensation error |u + f_t| over the sample [N]")
    ax.set_ylabel("fitness F (eq 19) the learner computed")
    fig.colorbar(sc, label="E_n = ||f_n| - 10| [N] (clipped at 0.05)")
    ax.set_title("case 1, seed 0: with delta2 = 0.01 N, the normal-force term halves or keeps F\n"
                 "whatever the compensation error below about 0.1 N")
    paths.append(out / "fitness_vs_error.png")
    fig.savefig(paths[-1], dpi=100, bbox_inches="tight")
    plt.close(fig)
    return paths


def write(rundir: Path, out: Path) -> None:
    docs = out.parent
    figs = docs / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    lines = ["# Results: the paper beside our runs", "",
             "Generated by `frictionga results` from the outputs of `scripts/reproduce.sh "
             f"{rundir}` (every case through the node graph with recording; Table IV "
             "through the batch engine). Do not edit by hand: run `scripts/reproduce.sh` again.",
             "", "## The five cases", "",
             "Each row is one run through the node graph (seed 0), its numbers read back from "
             "its bag. Best fit: generation 50. Converged: the first generation from which "
             "every best-fit mu stays within 2 % of the true mu. Position error in mm, force "
             "error ||f_n| - 10| in N, max / rms over the run (learning included).", "",
             "| case | best fit mu_e / sigma_e | Δμ | Δσ | converged (gen) | position error "
             "max / rms | force error max / rms |", "|---|---|---|---|---|---|---|"]
    found = {}
    for name, _ in CASES:
        f = rundir / name / "summary.json"
        if f.is_file():
            found[name] = json.loads(f.read_text())
            lines.append(_case_row(name, found[name]))
    made_by = next((s["versions"] for s in found.values() if s.get("versions")), None)
    if made_by:
        lines[4:4] = ["Made with " + ", ".join(f"{k} {v}" for k, v in made_by.items())
                      + " (each run's summary.json `versions`; the install is "
                      "requirements.lock's, scripts/env.sh).", ""]
    lines += ["", "What the paper says and what we see:", ""]
    for name, claim in CASES:
        if name not in found:
            continue
        s = found[name]
        lines += [f"### {name}", "", f"- Paper: {claim}"]
        if s["generations"]:
            lines.append(f"- Measured: best fit at generation 50 mu_e = "
                         f"{s['generations'][-1]['mu']:.4f}, sigma_e = "
                         f"{s['generations'][-1]['sigma']:.3f} (true {s['mu']}, {s['sigma']}); "
                         f"Δμ = {s['delta_mu']:.4f}, Δσ = {s['delta_sigma']:.3f} over "
                         f"generations 41-50.")
        else:
            lines.append(f"- Measured: position error up to {s['position_error_max'] * 1e3:.1f} "
                         f"mm, force error up to {s['force_error_max']:.2f} N.")
        lines.append("")
        for fig in ("tracking", "learning"):
            src = rundir / name / "figures" / f"{fig}.png"
            if src.is_file():
                dst = figs / f"{name}_{fig}.png"
                shutil.copyfile(src, dst)
                lines.append(f"![{name} {fig}](figures/{dst.name})")
        lines.append("")

    lines += ["## Table IV", ""]
    stats = {}
    for key, indexing, elite in VARIANTS:
        f = rundir / "table_iv" / key / "table_iv.json"
        if f.is_file():
            stats[key] = _table_iv_stats(f)
    paper = [v for runs in PAPER_TABLE_IV.values() for v in runs]
    pm, ps = np.array([v[0] for v in paper]), np.array([v[1] for v in paper])
    p2 = sum(v[0] <= 0.02 * mu for mu, runs in PAPER_TABLE_IV.items() for v in runs)
    lines += ["50 runs (mu = 0.1 ... 1.0, sigma = 2 mu, seeds 1-5), Δ over generations 41-50. "
              "Variants: E_t time indexing (paper: errors at k+1 as printed; held: errors at k, "
              "consistent with the held torque) and elitism (best individual kept).", "",
              "| | runs with Δμ < 0.0005 | runs with Δμ ≤ 2 % of μ | median Δμ | max Δμ | "
              "median Δσ | median Δσ/σ | max Δσ |", "|---|---|---|---|---|---|---|---|",
              f"| paper (Table IV) | {(pm < 5e-4).sum()} of 50 | {p2} of 50 | {np.median(pm):.3f} | "
              f"{pm.max():.3f} | {np.median(ps):.3f} | - | {ps.max():.3f} |"]
    for key, indexing, elite in VARIANTS:
        if key in stats:
            st = stats[key]
            lines.append(f"| ours: indexing {indexing}, elitism {'on' if elite else 'off'} | "
                         f"{st['mu_ok']} of {st['n']} | {st['mu_2pct']} of {st['n']} | "
                         f"{st['dm_med']:.3f} | {st['dm_max']:.3f} | {st['ds_med']:.3f} | "
                         f"{st['ds_rel_med']:.0%} | {st['ds_max']:.3f} |")
    default = rundir / "table_iv" / "paper_noelite" / "table_iv.md"
    if default.is_file():
        shutil.copyfile(default, docs / "table_iv.md")
        lines += ["", "The full table for the default settings, run by run beside the paper's: "
                      "[table_iv.md](table_iv.md)."]

    noise = {fn: rundir / "table_iv" / f"noise_fn_{fn}" / "table_iv.json"
             for fn in ("0.001", "0.01")}
    if all(f.is_file() for f in noise.values()):
        lines += ["", "## Noise on the normal force", "",
                  "The paper (case 2): with noise up to 0.1 %, 0.5 %, 0.1 % on x1, x1dot, f_n "
                  "the learning still works; with 1 % on f_n, sigma fails while mu is still "
                  "found. Ours: case 2's noise with 0.1 % and with 1 % on f_n, mu = 0.5, "
                  "sigma = 2.0, seeds 1-5, Δ over generations 41-50.", "",
                  "| noise on f_n | Δμ, runs 1-5 | Δσ, runs 1-5 |", "|---|---|---|"]
        for fn, f in noise.items():
            (row,) = json.loads(f.read_text())["rows"]
            lines.append(f"| {float(fn):.1%} | " + ", ".join(f"{r['delta_mu']:.3f}"
                                                            for r in row["runs"])
                         + " | " + ", ".join(f"{r['delta_sigma']:.3f}" for r in row["runs"])
                         + " |")
    cmp_file = rundir / "compare" / "compare.json"
    if cmp_file.is_file():
        rows = json.loads(cmp_file.read_text())
        lines += ["", "## Learners compared", "",
                  "The paper's GA (`ga`) beside the learners of this project (`learner` "
                  "parameter; docstrings of frictionga_ros/core/learner.py, regression.py, "
                  "adaptive.py and observer.py): `ga_regression`, a GA judged by the rms "
                  "residual of the friction regression over every recorded sample; `rls`, "
                  "recursive least squares on the same regression; `adaptive`, a Lyapunov "
                  "adaptive law on the tracking error s = edot + lambda e; `rls_extended`, "
                  "rls over eq 12 plus a Stribeck term and position harmonics; `dob`, a "
                  "disturbance observer on the friction residual; `rls_dob`, rls with that "
                  "observer. All under the paper's compensation law here (`measured`); the "
                  "laws are compared in the next section. `ideal` is u = -f_t (the test "
                  "oracle), `none` u = 0.", "", compare_pages.markdown(rows["rows"], rows["wall_s"])]
        for fig in compare_pages.figures(rows["rows"], figs):
            lines.append(f"![{fig.stem}](figures/{fig.name})")
    laws_file = rundir / "compensation" / "compare.json"
    if laws_file.is_file():  # frictionga compare --law ...: learners x laws
        rows = json.loads(laws_file.read_text())
        lines += ["", "## Compensation laws: learners x laws against the frictionless plant",
                  "", "Every learner under every compensation law (`compensation_law`, "
                  "frictionga_ros/core/compensation.py) and `true` (the true μ, σ under the "
                  "law), beside `frictionless` (the same plant with friction_model none and "
                  "no compensation: the limit of tracking), `ideal` and `none`; "
                  "[docs/compensation.md](compensation.md) has the discussion.", "",
                  compare_pages.law_markdown(rows["rows"], rows["wall_s"])]
        fig = compare_pages.reversal_figure(figs / "compensation_reversal.png",
                                      tuple(rows.get("laws") or params.LAWS))
        lines.append(f"![a reversal](figures/{fig.name})")
    plants_file = rundir / "compensation_plants" / "compare.json"
    if plants_file.is_file():  # frictionga compare --group plants --law ...
        rows = json.loads(plants_file.read_text())["rows"]
        lines += ["", "## Compensation on every plant, beside its frictionless run", "",
                  "Every learner under every compensation law on the native plant (the paper's "
                  "cases 1-5), the native plant with LuGre friction and MuJoCo, each run's "
                  "hold-phase position rms (the 10 s after the learning period) divided by the "
                  "frictionless run of the same plant and seed (friction_model none, no "
                  "compensation: the limit of tracking); generated by `frictionga compare "
                  f"--group plants --law ...` ({len(rows)} runs).", ""]
        lines += plants_compare.markdown(rows, plants_compare.combos(
            rows, compare.REFERENCES, compare.UNDER_LAWS), compare.SPARE_SIGN_CHANGES)
    lines += delay_section(rundir, figs)
    lines += noise_section(rundir, figs)
    study_md = rundir / "study" / "study.md"
    if study_md.is_file():  # frictionga sweep ga-study: its own section, its figure
        fig = rundir / "study" / "figures" / "ga_study.png"
        if fig.is_file():
            shutil.copyfile(fig, figs / fig.name)
        lines += ["", study_md.read_text().rstrip("\n")]
    plants_md = rundir / "plants" / "plants.md"
    if plants_md.is_file():  # frictionga sweep plants
        lines += ["", plants_md.read_text().rstrip("\n")]
    lines += ["", "## Where we differ from the paper, and why", ""]
    ev = evidence_figures(figs)
    lines += [
        "Our Coulomb coefficient lands near the true value (Δμ of a few hundredths at most in "
        "most runs), but not on it as the paper's Table IV reports (Δμ = 0.000 in 48 of 50 "
        "runs), and our viscous coefficient is poorly determined (median Δσ of the order of "
        "σ itself, where the paper reports mostly 0.00x). We did not tune anything to close "
        "the gap. The evidence points at the fitness itself:", "",
        "1. Within one sample the fitness depends on (mu_e, sigma_e) only through "
        "mu_e |f_n| + sigma_e |v|. With |f_n| = 10 N and |v| below 0.173 m/s, the Coulomb term "
        "dominates and the fitness is a long valley in which sigma_e is almost free (first "
        "figure): a change of 1 N s/m in sigma_e costs at most 0.17 N, the same as a change "
        "of 0.017 in mu_e.", "",
        "2. The fitness the learner really computes (second figure) tracks the true "
        "compensation error |u + f_t| well (E_t, eq 17, agrees with it to about 0.01 N "
        "median), but the normal-force factor (1 + exp(-E_n/delta2)) with delta2 = 0.01 N "
        "swings between 1 and 2 with disturbances of the normal force that the previous "
        "candidates left behind. Among candidates whose compensation error is below about "
        "0.1 N, that factor, not the error, decides who is best: the roulette and the "
        "best-fit record then pick among the valley at random.", "",
        "3. Each candidate is judged on one sample, at one speed; the paper's Table IV "
        "accuracy would need the GA to separate compensation errors of a few hundredths of "
        "a newton, below that noise floor.", ""]
    lines += [f"![{p.stem}](figures/{p.name})" for p in ev]
    out.write_text("\n".join(lines) + "\n")


def delay_section(rundir: Path, figs: Path) -> list[str]:
    """The loop-delay section from ``rundir/delay/compare.json`` (frictionga compare --law
    ... --delay ...), its figure into ``figs``; [] when the run has none."""
    f = rundir / "delay" / "compare.json"
    if not f.is_file():
        return []
    data = json.loads(f.read_text())
    rows = data["rows"]
    dt = params.load_case("case1", data.get("set") or {}).dt
    fig = delay_compare.figure(rows, dt, figs / "delay.png")
    given = ", ".join(f"{k} {v}" for k, v in (data.get("set") or {}).items()) or "the defaults"
    return ["", "## Loop delay: learners x laws x delay", "",
            "The torque computed from the measurement at t_k acts from t_k + D dt on "
            "(`loop_delay`, core/delay.py; fractional D splits the plant's step), as in a graph "
            "whose messages take time; `trace`: each command's delay as a free-running graph "
            "had it (`loop_delay_trace`, from `frictionga replay --trace`). Every run with "
            f"{given}; generated by `frictionga compare --law ... --delay ...`. "
            "[docs/compensation.md](compensation.md#loop-delay) has the discussion.", "",
            delay_compare.markdown(rows, dt, data.get("wall_s")),
            f"![hold rms against delay](figures/{fig.name})"]


def noise_section(rundir: Path, figs: Path) -> list[str]:
    """The noise section from ``rundir/noise/compare.json`` (frictionga compare --noise all),
    its figure into ``figs``; [] when the run has none."""
    f = rundir / "noise" / "compare.json"
    if not f.is_file():
        return []
    data = json.loads(f.read_text())
    fig = noise_compare.figure(data["rows"], figs / "noise.png")
    return ["", "## Noise: the regression learners x sensor noise", "",
            "Least squares (`regression_instruments: none`) and instrumental variables (`+iv`: "
            "`reference`) under five sensor models; generated by `frictionga compare --noise "
            "all`. [docs/learners.md](learners.md#under-sensor-noise) has the discussion.", "",
            noise_compare.markdown(data["rows"], data.get("wall_s")),
            f"![the estimates' error against noise](figures/{fig.name})"]


def main(args) -> int:
    rundir = Path(args.rundir)
    if not rundir.is_dir():
        raise params.ParameterError(f"{rundir} is not a folder of reproduce.sh outputs")
    out = Path(args.out)
    write(rundir, out)
    print(f"wrote {out}")
    return 0
