"""``frictionga compare --noise LEVEL[,LEVEL...]``: every regression learner x noise level.

Each level is a sensor model over the recommended configuration (config/recommended.yaml:
rls_dob, the desired law, 20 s) on Table IV's runs (mu = 0.1 ... 1.0, sigma = 2 mu, seeds
1-5: 50 a cell); the learners are rls, rls_dob and rls_extended, each by least squares and by
instrumental variables (``+iv``: regression_instruments reference), beside the frictionless
plant with the same noise. The columns are the issue's: Delta mu and Delta sigma of Table IV
(counted against GOAL, 30x against GOAL_30X), how often the stated intervals (summary.json's
estimate, core/uncertainty.py) cover the true mu and sigma, and the hold-phase position rms
over the frictionless plant's with the same noise, seed and pair.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core import params
from .compare import GOAL, table_iv_runs

#: the noise levels: paper (case 2's noise), 10 and 30 times it, the issue's absolute noise
#: of a real sensor, and the sensors case
LEVELS = ("paper", "10x", "30x", "absolute", "sensors")
NOISE = ("noise_x1", "noise_x1dot", "noise_f_n")
ABSOLUTE = {"noise_x1": 1e-5, "noise_x1dot": 0.005, "noise_f_n": 0.1, "noise_relative": False}
LEARNERS = ("rls", "rls+iv", "rls_dob", "rls_dob+iv", "rls_extended", "rls_extended+iv")
GOAL_30X = {"delta_mu": 0.01, "delta_sigma": 0.2}


def level(name: str) -> tuple[str, dict]:
    """(case file, overrides) of a level: the recommended configuration with case 2's noise
    amplitudes (config/case2.yaml) times 1, 10 or 30, or with ABSOLUTE; the sensors case."""
    if name == "sensors":
        return "sensors", {}
    if name == "absolute":
        return "recommended", dict(ABSOLUTE)
    case2 = params.load_case("case2")
    scale = {"paper": 1, "10x": 10, "30x": 30}[name]
    return "recommended", {k: round(scale * getattr(case2, k), 12) for k in NOISE}


def levels_of(arg: list[str] | None, others=None) -> tuple[str, ...]:
    """The levels of --noise (comma separated, repeatable; ``all``: every one); ``others``:
    whether --law, --delay or --group were given too (refused with --noise)."""
    names = tuple(n for a in arg or () for n in a.split(","))
    if names and others:
        raise params.ParameterError("--noise compares the regression learners x noise levels on "
                                    "their own: not with --law, --delay or --group")
    if "all" in names:
        return LEVELS
    for n in names:
        if n not in LEVELS:
            raise params.ParameterError(f"--noise {n!r}: the levels are {', '.join(LEVELS)}, all")
    return names


def tasks(levels: tuple[str, ...], extra: dict, learners: tuple[str, ...] = LEARNERS,
          seeds: int = 5) -> list[tuple]:
    """compare._one's tasks: (group, case, overrides, method, level, extra)."""
    out = []
    for name in levels:
        case, noise = level(name)
        for over in table_iv_runs(seeds):
            out.append(("noise", case, over, "frictionless", name, {**noise, **extra}))
            for m in learners:
                iv = {} if m.endswith("+iv") else {"regression_instruments": "none"}
                out.append(("noise", case, over, m, name, {**noise, **iv, **extra}))
    return out


def _key(r: dict) -> tuple:
    return (r["variant"], r["mu"], r["sigma"], r["seed"])


def cells(rows: list[dict]) -> dict[tuple[str, str], dict]:
    """Per (method, level): runs, the counts within the goal, medians, coverage, tracking."""
    ref = {_key(r): r for r in rows if r["method"] == "frictionless" and "stopped" not in r}
    out: dict[tuple[str, str], dict] = {}
    for r in rows:
        if r["method"] == "frictionless":
            continue
        c = out.setdefault((r["method"], r["variant"]), {"runs": 0, "stops": 0, "dmu": [],
                                                         "dsigma": [], "cover_mu": 0,
                                                         "cover_sigma": 0, "stated": 0,
                                                         "ratio": []})
        c["runs"] += 1
        if "stopped" in r:
            c["stops"] += 1
            continue
        c["dmu"].append(r["delta_mu"])
        c["dsigma"].append(r["delta_sigma"])
        if r.get("covers_mu") is not None:
            c["stated"] += 1
            c["cover_mu"] += bool(r["covers_mu"])
            c["cover_sigma"] += bool(r["covers_sigma"])
        base = ref.get(_key(r))
        if base is not None:
            c["ratio"].append(r["pos_rms_hold"] / base["pos_rms_hold"])
    for (_, name), c in out.items():
        goal = GOAL_30X if name == "30x" else GOAL
        c["within_mu"] = int(sum(d <= goal["delta_mu"] for d in c["dmu"]))
        c["within_sigma"] = int(sum(d <= goal["delta_sigma"] for d in c["dsigma"]))
    return out


def _med(v: list) -> float:
    return float(np.median(v)) if v else math.nan


def markdown(rows: list[dict], wall: float | None = None) -> str:
    """The tables: accuracy, coverage and tracking per learner (rows) and level (columns)."""
    cs = cells(rows)
    levels = list(dict.fromkeys(r["variant"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows if r["method"] != "frictionless"))
    head = "| learner | " + " | ".join(levels) + " |"
    sep = "|---|" + "---|" * len(levels)

    def table(fmt) -> list[str]:
        lines = [head, sep]
        for m in methods:
            lines.append(f"| {m} | " + " | ".join(fmt(cs[(m, lv)]) if (m, lv) in cs else "-"
                                                   for lv in levels) + " |")
        return lines

    def accuracy(c) -> str:
        stops = f"; {c['stops']} stopped" if c["stops"] else ""
        return (f"{c['within_mu']}, {c['within_sigma']} of {c['runs']} "
                f"(Δμ {_med(c['dmu']):.4f}, Δσ {_med(c['dsigma']):.3f}){stops}")

    def coverage(c) -> str:
        if not c["stated"]:
            return "none stated"
        return (f"μ {100 * c['cover_mu'] / c['stated']:.0f} %, "
                f"σ {100 * c['cover_sigma'] / c['stated']:.0f} %")

    def tracking(c) -> str:
        return f"{_med(c['ratio']):.3f} ({max(c['ratio']):.3f})" if c["ratio"] else "-"

    seeds = max(r["seed"] for r in rows)
    lines = [f"Every learner x noise level over Table IV's runs (mu = 0.1 ... 1.0, sigma = 2 mu, "
             f"seeds 1-{seeds}), on the recommended configuration (20 s; the desired law)"
             + (f"; {len(rows)} runs in {wall:.0f} s" if wall else "") + ".", "",
             ("Levels: paper = case 2's relative noise (0.1 / 0.5 / 0.1 % on x1, x1dot, f_n); "
             "10x and 30x of it; absolute = x1 ± 10 µm, x1dot ± 5 mm/s, f_n ± 0.1 N; "
             "sensors = config/sensors.yaml (encoders of 2^18 counts, velocity differenced "
             "and filtered at 50 Hz, F/T noise ± 0.1 N, bias 0.1 N, drift 0.002 N/s)."), "",
             ("#### Runs within Δμ ≤ 0.005 and Δσ ≤ 0.1 (30x: 0.01 and 0.2), medians in "
             "brackets"), ""]
    lines += table(accuracy)
    lines += ["", "#### The stated 95 % intervals: how often they cover the true μ and σ", ""]
    lines += table(coverage)
    lines += ["", ("#### Hold-phase position rms over the frictionless plant's with the same "
              "noise (median, max in brackets)"), ""]
    lines += table(tracking)
    lines.append("")
    return "\n".join(lines)


def write(out: Path, rows: list[dict], wall: float) -> int:
    """compare.md and figures/noise.png of the rows in ``out``, the tables printed."""
    md = markdown(rows, wall)
    (out / "compare.md").write_text("# Noise compared\n\n" + md)
    figure(rows, out / "figures" / "noise.png")
    print(md)
    print(f"{len(rows)} runs in {wall:.1f} s; wrote {out / 'compare.json'}, "
          f"{out / 'compare.md'} and {out / 'figures'}")
    return 0


def figure(rows: list[dict], path: Path) -> Path:
    """Median Δμ and Δσ against the noise level, one line per learner."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cs = cells(rows)
    levels = list(dict.fromkeys(r["variant"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows if r["method"] != "frictionless"))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    x = np.arange(len(levels))
    for i, m in enumerate(methods):
        style = {"color": plt.get_cmap("tab10")(i // 2), "ls": "-" if m.endswith("+iv") else ":",
                 "marker": "o", "ms": 4, "label": m}
        for ax, key in zip(axes, ("dmu", "dsigma")):
            ax.plot(x, [_med(cs[(m, lv)][key]) if (m, lv) in cs else math.nan for lv in levels],
                    **style)
    for ax, name, goal in zip(axes, ("Δμ", "Δσ"), (GOAL["delta_mu"], GOAL["delta_sigma"])):
        ax.axhline(goal, color="k", lw=0.8, ls="--")
        ax.set_xticks(x, levels)
        ax.set_yscale("log")
        ax.set_xlabel("noise level")
        ax.set_ylabel(f"median {name} (Table IV's 50 runs)")
    axes[1].legend(fontsize=8)
    fig.suptitle("The estimates' error against noise (dashed: the goal; solid: instruments)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
