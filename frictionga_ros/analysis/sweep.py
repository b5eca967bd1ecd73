"""``frictionga sweep table-iv``: the paper's Table IV, mu = 0.1 ... 1.0 with sigma = 2 mu, runs
with seeds 1..R each, case 1's settings otherwise, through the batch engine on every core."""
from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from ..core import params as P

MUS = tuple(round(0.1 * i, 1) for i in range(1, 11))

# Table IV of the paper: (delta_mu, delta_sigma) of runs 1-5 for each mu (sigma = 2 mu)
PAPER_TABLE_IV = {
    0.1: [(0.000, 0.000), (0.000, 0.000), (0.000, 0.000), (0.000, 0.011), (0.000, 0.000)],
    0.2: [(0.000, 0.000), (0.000, 0.085), (0.000, 0.000), (0.000, 0.082), (0.000, 0.000)],
    0.3: [(0.000, 0.004), (0.000, 0.008), (0.000, 0.000), (0.000, 0.068), (0.000, 0.011)],
    0.4: [(0.000, 0.003), (0.006, 0.105), (0.000, 0.088), (0.000, 0.020), (0.000, 0.019)],
    0.5: [(0.000, 0.005), (0.000, 0.007), (0.000, 0.002), (0.000, 0.002), (0.000, 0.006)],
    0.6: [(0.000, 0.000), (0.000, 0.000), (0.000, 0.028), (0.000, 0.000), (0.000, 0.023)],
    0.7: [(0.000, 0.000), (0.000, 0.002), (0.000, 0.002), (0.000, 0.000), (0.000, 0.002)],
    0.8: [(0.000, 0.001), (0.003, 0.058), (0.000, 0.000), (0.000, 0.020), (0.000, 0.000)],
    0.9: [(0.000, 0.009), (0.000, 0.000), (0.000, 0.018), (0.000, 0.001), (0.000, 0.003)],
    1.0: [(0.000, 0.000), (0.000, 0.001), (0.000, 0.005), (0.000, 0.001), (0.000, 0.001)],
}


def sweep_params(mus, runs: int, overrides: dict, sigma_per_mu: float = 2.0) -> list[list]:
    """One list of Params per friction pair (sigma = sigma_per_mu * mu): seeds 1..runs."""
    return [[P.load_case("case1", {**overrides, "mu": mu, "sigma": round(sigma_per_mu * mu, 10),
                                   "seed": seed}) for seed in range(1, runs + 1)] for mu in mus]


def _chunk(plist):
    from .batch import run_batch
    return run_batch(plist)


def _warm() -> None:
    """Compile the batch kernels once, before the workers fork."""
    from .batch import run_batch
    run_batch([P.load_case("case1", {"population": 2, "generations": 1})])


def run_sweep(groups: list[list], workers: int = 0, progress: bool = True) -> list[list[dict]]:
    workers = workers or os.cpu_count() or 1
    _warm()
    results: list = [None] * len(groups)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=sum(len(g) for g in groups), unit="run", desc="Table IV")
    if workers == 1:
        for i, g in enumerate(groups):
            results[i] = _chunk(g)
            bar and bar.update(len(g))
    else:
        with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
            futures = {pool.submit(_chunk, g): i for i, g in enumerate(groups)}
            for f in as_completed(futures):
                results[futures[f]] = f.result()
                bar and bar.update(len(groups[futures[f]]))
    if bar:
        bar.close()
    return results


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


def main(args) -> int:
    overrides = dict(P.parse_assignment(s) for s in (args.set or []))
    mus = tuple(args.mu) if args.mu else MUS
    if args.runs < 1:
        raise P.ParameterError("--runs must be at least 1")
    groups = sweep_params(mus, args.runs, overrides, args.sigma_per_mu)  # validates first
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = run_sweep(groups, args.workers)
    wall = time.perf_counter() - t0
    rows = [{"mu": g[0].mu, "sigma": g[0].sigma,
             "runs": [{"seed": p.seed, "delta_mu": s["delta_mu"], "delta_sigma": s["delta_sigma"],
                       "summary": s} for p, s in zip(g, res)]} for g, res in zip(groups, results)]
    (out / "table_iv.json").write_text(json.dumps({"overrides": overrides, "runs": args.runs,
                                                   "rows": rows}, indent=1) + "\n")
    md = table_markdown(rows, args.runs)
    (out / "table_iv.md").write_text(md)
    print(md.split("| headline")[0].splitlines()[0])
    print("| headline" + md.split("| headline")[1])
    print(f"{sum(len(g) for g in groups)} runs in {wall:.2f} s; wrote {out / 'table_iv.json'} "
          f"and {out / 'table_iv.md'}")
    return 0
