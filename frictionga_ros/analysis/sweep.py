"""``frictionga sweep table-iv``: the paper's Table IV, mu = 0.1 ... 1.0 with sigma = 2 mu, runs
with seeds 1..R each, case 1's settings otherwise: a preset of ``frictionga sweep grid``
(analysis/grid.py: resumable, Parquet, local cores or a Dask cluster)."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from ..core import params
from . import grid, store, study
from .grid import Dim, Grid
from .paper import MUS, PAPER_TABLE_IV
from .store import METRICS


def table_iv_grid(mus, runs: int, overrides: dict, sigma_per_mu: float = 2.0):
    """Table IV as a grid: the pairs (mu, sigma_per_mu * mu) x seeds 1..runs, case 1."""
    if runs < 1:
        raise params.ParameterError("--runs must be at least 1")
    pairs = [(params.SPECS["mu"].check(mu), params.SPECS["sigma"].check(round(sigma_per_mu * mu, 10)))
             for mu in mus]
    return Grid(["case1"], [Dim(("mu", "sigma"), pairs)], list(range(1, runs + 1)),
                fixed=overrides)


def summary_of(row: dict) -> dict:
    """The summary.json schema of a stored run (its generations rebuilt from the store)."""
    values = {k: row[k] for k in params.defaults() if k in row}
    gens = [{"gen": i + 1, "mu": m, "sigma": s, "fitness": f} for i, (m, s, f) in
            enumerate(zip(row["gen_mu"], row["gen_sigma"], row["gen_fitness"]))]
    out = {"case": row["case"], "seed": row["seed"], "mu": row["mu"], "sigma": row["sigma"],
           "samples": params.validate(values).samples, "generations": gens,
           **{k: row[k] for k in METRICS}, "wall_s": row["wall_s"], "params": values,
           "static_fit": {"mu": row["fit_mu"], "sigma": row["fit_sigma"],
                          "rms": row["fit_rms"]}}
    if row["stopped"]:
        out.update(stopped=row["stopped"], stop_reason=row["stop_reason"])
    return out


def table_markdown(rows: list[dict], runs: int) -> str:
    """Table IV laid out as in the paper, each cell 'ours (paper)'."""
    fmt = (lambda x: "-" if x is None else f"{x:.3f}")
    lines = ["# Table IV: deviations over generations 41-50, ours (paper)", "",
             "Δ = mean over generations 41-50 of |best-fit estimate - true value| (the paper's "
             "definition). Ours: `frictionga sweep table-iv`, seeds 1..%d, case 1's settings; "
             "paper: Liaw & Huang (1998), Table IV." % runs]
    for key, sym in (("delta_mu", "Δμ"), ("delta_sigma", "Δσ")):
        lines += ["", f"## {sym}", "", "| friction | " + " | ".join(
            f"run {r}" for r in range(1, runs + 1)) + " |", "|---|" + "---|" * runs]
        col = 0 if key == "delta_mu" else 1
        for row in rows:
            paper = PAPER_TABLE_IV.get(row["mu"], [])
            cells = [f"{r[key]:.3f} ({fmt(paper[i][col] if i < len(paper) else None)})"
                     for i, r in enumerate(row["runs"])]
            lines.append(f"| μ = {row['mu']:.1f}, σ = {row['sigma']:.1f} | " + " | ".join(cells)
                         + " |")
    ours = [r for row in rows for r in row["runs"]]
    paper = [v for row in rows for v in PAPER_TABLE_IV.get(row["mu"], [])[:runs]]
    lines += ["", "| headline | ours | paper |", "|---|---|---|"]
    lines.append(f"| runs with Δμ < 0.0005 | {sum(r['delta_mu'] < 5e-4 for r in ours)} of "
                 f"{len(ours)} | {sum(v[0] < 5e-4 for v in paper)} of {len(paper)} |")
    lines.append(f"| largest Δμ | {max(r['delta_mu'] for r in ours):.3f} | "
                 f"{max((v[0] for v in paper), default=float('nan')):.3f} |")
    lines.append(f"| largest Δσ | {max(r['delta_sigma'] for r in ours):.3f} | "
                 f"{max((v[1] for v in paper), default=float('nan')):.3f} |")
    lines.append(f"| median Δσ | {sorted(r['delta_sigma'] for r in ours)[len(ours) // 2]:.3f} | "
                 f"{sorted(v[1] for v in paper)[len(paper) // 2] if paper else float('nan'):.3f} |")
    return "\n".join(lines) + "\n"


def table_iv(args) -> int:
    overrides = dict(params.parse_assignment(s) for s in (args.set or []))
    mus = tuple(args.mu) if args.mu else MUS
    g = table_iv_grid(mus, args.runs, overrides, args.sigma_per_mu)
    out = Path(args.out)
    res = grid.run_grid(g, out, args.workers, args.scheduler, args.task_size,
                     progress=not args.no_progress, desc="Table IV")
    stored = {r["run_id"]: r for r in store.Store(out).read()}
    rows = []
    for mu, sigma in g.dims[0].values:
        runs = [stored[store.run_id(d)] for d in g.runs() if d["mu"] == mu and d["sigma"] == sigma]
        rows.append({"mu": mu, "sigma": sigma, "runs": [
            {"seed": r["seed"], "delta_mu": r["delta_mu"], "delta_sigma": r["delta_sigma"],
             "summary": summary_of(r)} for r in runs]})
    (out / "table_iv.json").write_text(json.dumps({"overrides": overrides, "runs": args.runs,
                                                   "rows": rows}, indent=1) + "\n")
    md = table_markdown(rows, args.runs)
    (out / "table_iv.md").write_text(md)
    print(md.split("| headline")[0].splitlines()[0])
    print("| headline" + md.split("| headline")[1])
    print(grid.summary_line(res, out))
    print(f"wrote {out / 'table_iv.json'} and {out / 'table_iv.md'}")
    return 0


def main(args) -> int:
    if getattr(args, "scheduler", None) and args.workers:
        raise params.ParameterError("--workers is for this machine's cores; with --scheduler the "
                               "cluster's workers run the tasks")
    try:
        if args.which == "grid":
            return grid.main(args)
        if args.which == "table-iv":
            return table_iv(args)
        if args.which == "plants":
            return study.plants_main(args)
        return study.main(args)
    except KeyboardInterrupt:
        print(f"frictionga sweep: interrupted; every finished task is in {args.out}/runs; the "
              f"same command resumes the sweep", file=sys.stderr)
        return 130
