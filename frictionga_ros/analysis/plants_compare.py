"""``frictionga compare --group plants --law ...``: the learners x laws comparison of
:mod:`.compare` on every plant, each beside that plant's frictionless run.

Plants: the native plant with eq 12 for the paper's cases 1-5, the native plant with LuGre
friction (case 1's settings) and MuJoCo (case 1); seeds 0-4; 20 s runs (10 s learning, 10 s
holding). For each learner (and ``true``) under each law the table gives, per plant, the
hold-phase position rms over the frictionless run's of the same plant and seed (median and
largest over the seeds), against the goals of the compensation issues: 1.2 x on the paper's
cases 1, 2 and 4, 1.5 x on Stribeck (case 3), position-dependent friction (case 5) and LuGre,
2 x on MuJoCo. Runs a plant's safety limit stopped are counted, not aggregated.
"""
from __future__ import annotations

import math

import numpy as np

#: name -> (case, overrides): the plants of the comparison
PLANTS = {
    "case 1": ("case1", {}), "case 2": ("case2", {}), "case 3 (Stribeck)": ("case3", {}),
    "case 4 (H error)": ("case4", {}), "case 5 (position)": ("case5", {}),
    "LuGre": ("case1", {"friction_model": "lugre"}), "MuJoCo": ("case1", {"engine": "mujoco"}),
}
#: hold rms over the frictionless run's that each plant's goal allows
GOAL = {"case 1": 1.2, "case 2": 1.2, "case 4 (H error)": 1.2, "case 3 (Stribeck)": 1.5,
        "case 5 (position)": 1.5, "LuGre": 1.5, "MuJoCo": 2.0}
SEEDS = range(5)


def scenarios() -> list[tuple[str, str, dict]]:
    """(group, case, overrides) of every run, without the method (as compare.scenarios)."""
    return [("plants", case, {**over, "seed": seed, "plant": name})
            for name, (case, over) in PLANTS.items() for seed in SEEDS]


def plant_of(row: dict) -> str:
    return row["overrides"]["plant"]


def _cell(ratios: list[float], goal: float) -> str:
    if not ratios:
        return "-"
    med, top = float(np.median(ratios)), max(ratios)
    return f"{med:.2f} ({top:.2f}){' ✓' if top <= goal else ''}"


def combos(rows: list[dict], references: tuple[str, ...], methods: tuple[str, ...]) \
        -> list[tuple[str, str]]:
    """(method, law) of the rows in table order: the references, then each method under each
    law the rows have."""
    laws = [law for law in dict.fromkeys(r["law"] for r in rows) if law != "-"]
    return [(m, "-") for m in references] + [(m, law) for m in methods for law in laws]


def markdown(rows: list[dict], combos: list[tuple[str, str]], spare: int = 2) -> list[str]:
    """The table of the module docstring: a row per (method, law) of ``combos``, a column per
    plant; the first row the frictionless runs' hold rms in mm; the runs with a limit cycle
    (v changing sign while holding more than ``spare`` times a reversal beyond x1d_dot)."""
    rows = [r for r in rows if r["group"] == "plants"]
    if not rows:
        return []
    ok = [r for r in rows if "stopped" not in r]
    limit = {(plant_of(r), r["seed"]): r["pos_rms_hold"] for r in ok
             if r["method"] == "frictionless"}
    names = [n for n in PLANTS if any(plant_of(r) == n for r in rows)]
    lines = ["### Every plant, each beside its own frictionless run (seeds 0-4)", "",
             "Hold rms over the frictionless run's, median (largest) over the seeds; ✓: every "
             "seed within the plant's goal (" + ", ".join(f"{n} {GOAL[n]} x" for n in names)
             + "); stopped: runs a safety limit ended; limit cycles: runs in which v changes "
             f"sign while holding more than {spare} times a reversal beyond x1d_dot.", "",
             "| method | law | " + " | ".join(names) + " | stopped | limit cycles |",
             "|---|---|" + "---|" * len(names) + "---|---|",
             "| frictionless, hold rms in mm | - | " + " | ".join(
                 f"{1e3 * float(np.median([v for (n, _), v in limit.items() if n == name])):.3f}"
                 for name in names) + " | 0 | - |"]
    for method, law in combos:
        mine = [r for r in rows if r["method"] == method and r["law"] == law]
        if not mine or method == "frictionless":
            continue
        ran = [r for r in mine if "stopped" not in r and math.isfinite(r["pos_rms_hold"])]
        cells = [_cell([r["pos_rms_hold"] / limit[(name, r["seed"])] for r in ran
                        if plant_of(r) == name and (name, r["seed"]) in limit], GOAL[name])
                 for name in names]
        stopped = sum("stopped" in r for r in mine)
        cycles = sum(r.get("v_sign_changes_hold", 0) > r.get("x1d_dot_sign_changes_hold", 0)
                     + spare * r.get("reversals_hold", 0) for r in mine if "stopped" not in r)
        lines.append(f"| {method} | {law} | " + " | ".join(cells) + f" | {stopped} | {cycles} |")
    return lines + [""]
