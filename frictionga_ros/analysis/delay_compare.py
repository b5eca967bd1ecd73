"""``frictionga compare --law ... --delay D[,D...]``: every learner x law x loop delay.

Each run of compare.law_tasks (learners and ``true`` under each law, beside the references)
once per loop delay D, in samples of dt (``loop_delay`` = D dt; fractional D splits the
plant's step, core/delay.py), and, with ``--delay-trace FILE``, once more with the per-command
delays of FILE (``loop_delay_trace``, e.g. those ``frictionga replay --trace`` took from a
free-running graph; its column is ``trace``, and unless ``--set assumed_delay`` says
otherwise the controller and learners assume its median). Every row is set beside the
frictionless plant at D = 0 (the physical limit of the paper's loop) and at the same D (the
limit under that delay). The measures are compare.metrics' (hold and learning rms and max,
reversal peaks, limit cycles) plus the safety stops, which the tables count.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core import delay as core_delay
from ..core import params
from . import compare

TRACE = "trace"


def tasks(groups, laws, extra: dict, delays: tuple[float, ...],
          trace: str | None = None) -> list[tuple]:
    """compare.law_tasks once per delay (samples) and for the trace; each task's variant
    names its delay (str(D), or ``trace``)."""
    dt = params.load_case("case1", extra).dt
    out = []
    columns = [(f"{d:g}", {"loop_delay": d * dt}) for d in delays]
    if trace:
        ns = core_delay.read_trace(trace)
        assumed = float(np.median(ns[ns >= 0])) * 1e-9 if (ns >= 0).any() else 0.0
        columns.append((TRACE, {"loop_delay_trace": str(trace),
                                "assumed_delay": extra.get("assumed_delay", assumed)}))
    if "0" not in [c for c, _ in columns]:  # the frictionless plant at D = 0, for every row
        columns.insert(0, ("0", {"loop_delay": 0.0}))
        only_reference = True
    else:
        only_reference = False
    for column, over in columns:
        for g, c, o, m, _, e in compare.law_tasks(groups, laws, {**extra, **over}):
            if only_reference and column == "0" and m != "frictionless":
                continue
            out.append((g, c, o, m, column, e))
    return out


def _ratio(rows: list[dict], column: str, method: str, law: str, ref_column: str) -> list:
    """hold rms / the frictionless run's of the same scenario at ``ref_column``; inf for a
    safety stop."""
    ref = {compare_key(r): r for r in rows if r["method"] == "frictionless"
           and r["variant"] == ref_column and "stopped" not in r}
    out = []
    for r in rows:
        if r["method"] == method and r["law"] == law and r["variant"] == column:
            base = ref.get(compare_key(r))
            if "stopped" in r:
                out.append(math.inf)
            elif base is not None:
                out.append(r["pos_rms_hold"] / base["pos_rms_hold"])
    return out


def compare_key(r: dict) -> tuple:
    o = r["overrides"]
    return (r["group"], r["case"], o.get("mu"), o.get("sigma"), o.get("seed"),
            o.get("noise_f_n"), o.get("plant"))


def columns_of(rows: list[dict]) -> list[str]:
    cols = sorted({r["variant"] for r in rows if r["variant"] != TRACE}, key=float)
    return cols + ([TRACE] if any(r["variant"] == TRACE for r in rows) else [])


def combos(rows: list[dict]) -> list[tuple[str, str]]:
    seen = dict.fromkeys((r["method"], r["law"]) for r in rows)
    return [c for c in seen if c[0] != "frictionless"] + [("frictionless", "-")]


def _cell(vals: list) -> str:
    stops = sum(1 for v in vals if v == math.inf)
    ok = [v for v in vals if v != math.inf]
    if not vals:
        return "-"
    med = f"{np.median(ok):.2f}" if ok else "stop"
    return med + (f" ({stops} stop{'s' * (stops > 1)})" if stops and ok else "")


def markdown(rows: list[dict], dt: float, wall: float | None = None) -> str:
    """The delay tables: hold rms over the frictionless plant's at D = 0 and at the same D,
    and the largest error while learning, per learner x law and delay."""
    cols = columns_of(rows)
    head = "| method | law | " + " | ".join(
        (f"{float(c) * dt * 1e3:g} ms" if c != TRACE else "free-running trace") for c in cols)
    sep = "|---|---|" + "---|" * len(cols)
    lines = ["Hold-phase position rms over the frictionless plant's (median over the runs; "
             "'stop': every run ended by a safety stop, '(n stops)': n did), per loop delay"
             + (f"; {len(rows)} runs in {wall:.0f} s" if wall else "") + ".", "",
             "#### Over the frictionless plant without delay (D = 0)", "", head + " |", sep]
    for method, law in combos(rows):
        lines.append(f"| {method} | {law} | " + " | ".join(
            _cell(_ratio(rows, c, method, law, "0")) for c in cols) + " |")
    lines += ["", "#### Over the frictionless plant at the same delay", "", head + " |", sep]
    for method, law in combos(rows):
        if method == "frictionless":
            continue
        lines.append(f"| {method} | {law} | " + " | ".join(
            _cell(_ratio(rows, c, method, law, c)) for c in cols) + " |")
    lines += ["", "#### Largest error while learning, mm (median; max in brackets)", "",
              head + " |", sep]
    for method, law in combos(rows):
        cells = []
        for c in cols:
            v = [r["pos_max_learn"] * 1e3 for r in rows if r["method"] == method
                 and r["law"] == law and r["variant"] == c and "stopped" not in r]
            cells.append(f"{np.median(v):.2f} ({max(v):.2f})" if v else "-")
        lines.append(f"| {method} | {law} | " + " | ".join(cells) + " |")
    lines.append("")
    return "\n".join(lines)


def figure(rows: list[dict], dt: float, path: Path) -> Path:
    """Hold rms (mm, median over the runs) against the loop delay, one line per learner +
    law; a safety stop in any run ends its line there."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cols = [c for c in columns_of(rows) if c != TRACE]
    x = [float(c) * dt * 1e3 for c in cols]
    fig, ax = plt.subplots(figsize=(9, 5.5))
    methods = list(dict.fromkeys(m for m, _ in combos(rows)))
    laws = list(dict.fromkeys(law for _, law in combos(rows) if law != "-"))
    colors = plt.get_cmap("tab20")
    for method, law in combos(rows):
        y = []
        for c in cols:
            m = [r for r in rows if r["method"] == method and r["law"] == law
                 and r["variant"] == c]
            if not m or any("stopped" in r for r in m):
                break
            y.append(float(np.median([r["pos_rms_hold"] for r in m])) * 1e3)
        style = {"color": "k", "ls": "--"} if method == "frictionless" else {
            "color": colors(methods.index(method) % 20),
            "ls": ("-", ":", "-.", (0, (5, 1)))[laws.index(law) % 4] if law in laws else "-"}
        if y:
            ax.plot(x[:len(y)], y, marker="o", ms=3, label=f"{method} + {law}" if law != "-"
                    else method, **style)
    ax.set_yscale("log")
    ax.set_xlabel("loop delay [ms]")
    ax.set_ylabel("hold-phase position rms [mm]")
    ax.set_title("Hold rms against loop delay (a line ends at its first safety stop)")
    ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
