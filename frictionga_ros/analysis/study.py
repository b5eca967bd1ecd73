"""``frictionga sweep ga-study``: the paper's GA over its own settings, and the learners side by
side, as two grids of ``frictionga sweep grid`` (resumable, Parquet, local or on Dask).

1. ``DIR/ga``: population N x mutation probability x bits (N_mu = N_sigma) x seeds, case 1
   (mu = 0.5, sigma = 2.0), the paper's learner ``ga``, N_gen = 50 (Table II) throughout, so
   that a run learns for N x 50 samples. 4 x 5 x 5 settings x 100 seeds = 10,000 runs.
2. ``DIR/learners``: every learner over Table IV's pairs (mu = 0.1 ... 1.0, sigma = 2 mu) x
   seeds 1-5, case 1's settings otherwise: 4 x 50 = 200 runs.

Writes DIR/study.json (the aggregates), DIR/study.md and DIR/figures/ga_study.png (heat
maps of the median Delta mu and Delta sigma over population x mutation probability, one
panel per number of bits). ``frictionga results`` puts study.md into docs/results.md.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core import params
from . import grid, store
from .paper import MUS, PAPER_TABLE_IV

POPULATIONS = (10, 20, 50, 100)
MUTATIONS = (0.001, 0.002, 0.005, 0.01, 0.02)
BITS = (8, 10, 12, 14, 16)


def ga_grid(seeds: list[int]) -> grid.Grid:
    return grid.Grid(["case1"], [
        grid.Dim(("population",), [(n,) for n in POPULATIONS]),
        grid.Dim(("mutation_probability",), [(m,) for m in MUTATIONS]),
        grid.Dim(("bits_mu", "bits_sigma"), [(b, b) for b in BITS])], seeds)


def learners_grid() -> grid.Grid:
    return grid.Grid(["case1"], [
        grid.Dim(("learner",), [(name,) for name in params.LEARNERS]),
        grid.Dim(("mu", "sigma"), [(mu, round(2 * mu, 10)) for mu in MUS])], list(range(1, 6)))


def _ok(rows):
    return [r for r in rows if not r["stopped"]]


def aggregate_ga(rows: list[dict]) -> dict:
    """Median Delta mu / Delta sigma per (bits, population, mutation) cell, and counts."""
    cells = {}
    for b in BITS:
        for n in POPULATIONS:
            for m in MUTATIONS:
                rs = [r for r in rows if (r["bits_mu"], r["population"],
                                          r["mutation_probability"]) == (b, n, m)]
                ok = _ok(rs)
                cells[f"{b}/{n}/{m}"] = {
                    "runs": len(rs), "stopped": len(rs) - len(ok),
                    "dm_median": float(np.median([r["delta_mu"] for r in ok])) if ok else None,
                    "ds_median": float(np.median([r["delta_sigma"] for r in ok])) if ok else None,
                    "mu_2pct": sum(r["delta_mu"] <= 0.02 * r["mu"] for r in ok)}
    return cells


def aggregate_learners(rows: list[dict]) -> dict:
    out = {}
    for name in params.LEARNERS:
        ok = _ok([r for r in rows if r["learner"] == name])
        dm = np.array([r["delta_mu"] for r in ok])
        ds = np.array([r["delta_sigma"] for r in ok])
        rel = np.array([r["delta_sigma"] / r["sigma"] for r in ok])
        out[name] = {"runs": len(ok), "dm_median": float(np.median(dm)),
                     "dm_max": float(dm.max()), "ds_median": float(np.median(ds)),
                     "ds_max": float(ds.max()), "ds_rel_median": float(np.median(rel)),
                     "mu_2pct": int(sum(dm <= 0.02 * np.array([r["mu"] for r in ok]))),
                     "sigma_5pct": int((rel <= 0.05).sum())}
    return out


def heatmaps(cells: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, len(BITS), figsize=(3.2 * len(BITS), 6.4), sharey=True)
    for row, (key, label) in enumerate((("dm_median", "median Δμ"),
                                        ("ds_median", "median Δσ (N s/m)"))):
        grids = [np.array([[cells[f"{b}/{n}/{m}"][key] or np.nan for m in MUTATIONS]
                           for n in POPULATIONS]) for b in BITS]
        vmax = np.nanmax([g.max() for g in grids])
        for col, (b, g) in enumerate(zip(BITS, grids)):
            ax = axes[row, col]
            im = ax.imshow(g, origin="lower", cmap="viridis", vmin=0.0, vmax=vmax,
                           aspect="auto")
            for i in range(len(POPULATIONS)):
                for j in range(len(MUTATIONS)):
                    ax.text(j, i, f"{g[i, j]:.3f}" if row == 0 else f"{g[i, j]:.2f}",
                            ha="center", va="center", fontsize=7,
                            color="white" if g[i, j] < 0.6 * vmax else "black")
            ax.set_xticks(range(len(MUTATIONS)), [str(m) for m in MUTATIONS], fontsize=7)
            ax.set_yticks(range(len(POPULATIONS)), [str(n) for n in POPULATIONS])
            ax.set_title(f"{label}, {b} bits", fontsize=9)
            if row == 1:
                ax.set_xlabel("mutation probability")
            if col == 0:
                ax.set_ylabel("population N")
        fig.colorbar(im, ax=list(axes[row]), shrink=0.8)
    fig.suptitle("The paper's GA on case 1 (μ = 0.5, σ = 2.0): median over seeds of Δ over "
                 "generations 41-50")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def markdown(study: dict, figure: str) -> str:
    ga, ln = study["ga"], study["learners"]
    cells = ga["cells"]
    best = min((c for c in cells.values() if c["ds_median"] is not None),
               key=lambda c: c["ds_median"])
    best_key = next(k for k, c in cells.items() if c is best)
    paper = cells["12/100/0.002"]
    paper_ds = float(np.median([v[1] for runs in PAPER_TABLE_IV.values() for v in runs]))
    lines = [
        "## The paper's GA over its own settings", "",
        f"`frictionga sweep ga-study --out DIR` (seeds {ga['seeds']}): the paper's GA on case "
        f"1 (μ = 0.5, σ = 2.0) over population N ∈ {list(POPULATIONS)} x mutation probability "
        f"∈ {list(MUTATIONS)} x bits N_μ = N_σ ∈ {list(BITS)}, N_gen = 50, each setting with "
        f"{ga['per_cell']} seeds: {ga['runs']} runs in {ga['wall_s']:.0f} s on "
        f"{ga['where']} ({ga['runs_per_s']:.0f} runs/s; {ga['stopped']} runs stopped by a "
        f"safety limit). Δ as in Table IV (generations 41-50). Each cell is the median over "
        f"its seeds.", "",
        f"![GA study](figures/{figure})", "",
        f"- The paper's setting (N = 100, p_m = 0.002, 12 bits): median Δμ = "
        f"{paper['dm_median']:.4f}, median Δσ = {paper['ds_median']:.3f}; Δμ within 2 % of μ "
        f"in {paper['mu_2pct']} of {paper['runs']} runs.",
        f"- The smallest median Δσ of the grid: {best['ds_median']:.3f} at bits/N/p_m = "
        f"{best_key} (median Δμ {best['dm_median']:.4f}); the paper's Table IV has median "
        f"Δσ {paper_ds:.3f}"
        + (f", {best['ds_median'] / paper_ds:.0f} times less: no setting of the paper's own "
           f"GA in this grid comes near it." if best["ds_median"] > 2 * paper_ds else
           ", within a factor of 2 of this setting's."), "",
        "## The learners over Table IV's pairs", "",
        f"`frictionga sweep ga-study` part 2: every learner on Table IV's 10 friction pairs x "
        f"seeds 1-5 ({ln['runs']} runs in {ln['wall_s']:.0f} s). Δ over the last 10 "
        f"generations (windows of N samples for the learners that are not GAs).", "",
        "| learner | runs | median Δμ | max Δμ | Δμ ≤ 2 % of μ | median Δσ | median Δσ/σ | "
        "max Δσ | Δσ ≤ 5 % of σ |", "|---|---|---|---|---|---|---|---|---|"]
    for name, a in ln["by_learner"].items():
        lines.append(f"| {name} | {a['runs']} | {a['dm_median']:.4f} | {a['dm_max']:.4f} | "
                     f"{a['mu_2pct']} | {a['ds_median']:.4f} | {a['ds_rel_median']:.1%} | "
                     f"{a['ds_max']:.4f} | {a['sigma_5pct']} |")
    return "\n".join(lines) + "\n"


def _run(runs: grid.Grid, out: Path, args, desc: str) -> tuple[list[dict], dict]:
    """Run what the store in ``out`` lacks of ``runs`` (the sweep's engine arguments), print
    its summary line; every stored row, and the counts and times of this invocation."""
    res = grid.run_grid(runs, out, args.workers, args.scheduler, args.task_size,
                     progress=not args.no_progress, desc=desc)
    print(grid.summary_line(res, out))
    rows = store.Store(out).read()
    return rows, {"runs": len(rows), "wall_s": res["wall_s"], "new": res["new"],
                  "runs_per_s": res["new"] / res["wall_s"] if res["new"] else float("nan"),
                  "stopped": sum(1 for r in rows if r["stopped"])}


def main(args) -> int:
    out = Path(args.out)
    seeds = grid.parse_seeds(args.seeds)
    where = args.scheduler or "this machine's cores"
    study = {}
    for part, runs in (("ga", ga_grid(seeds)), ("learners", learners_grid())):
        rows, info = _run(runs, out / part, args, f"study: {part}")
        info["where"] = where
        if part == "ga":
            info.update(cells=aggregate_ga(rows), seeds=f"{seeds[0]}-{seeds[-1]}",
                        per_cell=len(seeds))
        else:
            info.update(by_learner=aggregate_learners(rows))
        study[part] = info
    (out / "study.json").write_text(json.dumps(study, indent=1) + "\n")
    fig = heatmaps(study["ga"]["cells"], out / "figures" / "ga_study.png")
    md = markdown(study, fig.name)
    (out / "study.md").write_text(md)
    if args.markdown:
        Path(args.markdown).write_text(md)
    print(f"wrote {out / 'study.json'}, {out / 'study.md'} and {fig}")
    return 0


# ---------------------------------------------------------------------------------------------
# frictionga sweep plants: every learner against the native plant, LuGre friction and MuJoCo

PLANTS = (("native", "coulomb_viscous"), ("native", "lugre"), ("mujoco", "coulomb_viscous"))


def plants_grid(seeds: list[int]) -> grid.Grid:
    """Table IV's pairs x cases 1-2 x the three plants x every learner x seeds. For LuGre the
    pair sets Fc = mu x 10 N (mu |f_n^d|), Fs = 1.5 Fc and sigma2 = sigma, so that its
    static equivalent beyond a few vs is the pair itself."""
    pairs = [(mu, round(2 * mu, 10), round(10 * mu, 10), round(15 * mu, 10), round(2 * mu, 10))
             for mu in MUS]
    return grid.Grid(["case1", "case2"], [
        grid.Dim(("engine", "friction_model"), list(PLANTS)),
        grid.Dim(("learner",), [(name,) for name in params.LEARNERS]),
        grid.Dim(("mu", "sigma", "lugre_fc", "lugre_fs", "lugre_sigma2"), pairs)], seeds)


def aggregate_plants(rows: list[dict]) -> dict:
    out = {}
    for engine, model in PLANTS:
        for name in params.LEARNERS:
            rs = [r for r in rows if (r["engine"], r["friction_model"], r["learner"])
                  == (engine, model, name)]
            ok = _ok(rs)

            def med(key):
                vals = [r[key] for r in ok if r[key] == r[key]]
                return float(np.median(vals)) if vals else None
            out[f"{engine}/{model}/{name}"] = {
                "runs": len(rs), "stopped": len(rs) - len(ok),
                "dm": med("delta_mu"), "ds": med("delta_sigma"),
                "dm_fit": med("delta_mu_fit"), "ds_fit": med("delta_sigma_fit"),
                "fit_mu_rel": (float(np.median([r["fit_mu"] / r["mu"] for r in ok]))
                               if ok else None),
                "fit_sigma_rel": (float(np.median([r["fit_sigma"] / r["sigma"] for r in ok]))
                                  if ok else None),
                "fit_rms": med("fit_rms")}
    return out


def plants_markdown(agg: dict, info: dict) -> str:
    def f(x, nd=3):
        return "-" if x is None else f"{x:.{nd}f}"
    lines = [
        "## The learners against three plants", "",
        f"`frictionga sweep plants --out DIR` (seeds {info['seeds']}): every learner on Table "
        f"IV's 10 pairs x cases 1 and 2 x three plants: the native plant with eq 12, the "
        f"native plant with LuGre friction (Fc = 10 N x mu, Fs = 1.5 Fc, sigma2 = sigma; "
        f"[lugre.md](lugre.md)) and MuJoCo ([mujoco.md](mujoco.md)); {info['runs']} runs in "
        f"{info['wall_s']:.0f} s ({info['stopped']} stopped by a safety limit). Δ: Table IV's "
        f"mean |estimate - value| over the last 10 generations, against the true pair, and "
        f"against the **static fit**: the least-squares (mu*, sigma*) of -f_t sgn(v) = mu "
        f"|f_n| + sigma |v| over the run's true friction at |v| >= 0.01 m/s (what a static "
        f"model can at best represent; the true pair on the native plant). Medians over the "
        f"runs that were not stopped.", "",
        "| plant | learner | runs (stopped) | Δμ | Δσ | Δμ vs fit | Δσ vs fit | fit mu*/mu | "
        "fit sigma*/sigma | fit rms (N) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for key, a in agg.items():
        engine, model, name = key.split("/")
        plant = {"native/coulomb_viscous": "native, eq 12", "native/lugre": "native, LuGre",
                 "mujoco/coulomb_viscous": "MuJoCo"}[f"{engine}/{model}"]
        lines.append(f"| {plant} | {name} | {a['runs']} ({a['stopped']}) | {f(a['dm'], 4)} | "
                     f"{f(a['ds'])} | {f(a['dm_fit'], 4)} | {f(a['ds_fit'])} | "
                     f"{f(a['fit_mu_rel'])} | {f(a['fit_sigma_rel'])} | {f(a['fit_rms'])} |")
    return "\n".join(lines) + "\n"


def plants_main(args) -> int:
    out = Path(args.out)
    seeds = grid.parse_seeds(args.seeds)
    rows, info = _run(plants_grid(seeds), out, args, "plants")
    info["seeds"] = f"{seeds[0]}-{seeds[-1]}"
    agg = aggregate_plants(rows)
    (out / "plants.json").write_text(json.dumps({"info": info, "rows": agg}, indent=1) + "\n")
    md = plants_markdown(agg, info)
    (out / "plants.md").write_text(md)
    print(md)
    return 0
