"""``frictionga compare --out DIR``: the command: its arguments checked, the runs
(compare.py, delay_compare.py, noise_compare.py), then compare.json, compare.md and the
figures (compare_pages.py, delay_compare.py, noise_compare.py)."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..core import delay as core_delay
from ..core import params
from . import delay_compare, noise_compare
from .compare import law_tasks, run_compare, tasks
from .compare_pages import figures, law_markdown, markdown, reversal_figure


def _checked(args) -> tuple:
    """(groups, laws, extra, out, delays, trace) of the arguments, each checked."""
    groups = tuple(args.group) if args.group else None
    known = ("table_iv", "cases", "noise_f_n", "ratio", "ablation", "plants")
    for g in groups or ():
        if g not in known:
            raise params.ParameterError(f"--group {g!r}: known groups are {', '.join(known)}")
    laws = tuple(l for arg in (getattr(args, "law", None) or ()) for l in arg.split(","))
    if "plants" in (groups or ()) and not laws:
        raise params.ParameterError("--group plants compares learners x laws: give --law")
    for law in laws:
        if law not in params.LAWS:
            raise params.ParameterError(f"--law {law!r}: the laws are {', '.join(params.LAWS)}")
    extra = {}
    for item in getattr(args, "set", None) or ():
        name, value = params.parse_assignment(item)
        extra[name] = value
    params.load_case("case1", extra)  # every --set checked before anything runs
    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        raise params.ParameterError(f"--out {out} exists and is not empty; nothing is overwritten")
    delays = tuple(float(d) for arg in (getattr(args, "delay", None) or ())
                   for d in arg.split(","))
    trace = getattr(args, "delay_trace", None)
    if (delays or trace) and not laws:
        raise params.ParameterError("--delay compares learners x laws x delays: give --law")
    if trace:
        core_delay.read_trace(trace)  # checked before anything runs
    return groups, laws, extra, out, delays, trace


def main(args) -> int:
    groups, laws, extra, out, delays, trace = _checked(args)
    noise = noise_compare.levels_of(getattr(args, "noise", None), delays or trace or laws
                                    or groups)
    if noise:
        todo = noise_compare.tasks(noise, extra, seeds=getattr(args, "seeds", None) or 5)
    elif delays or trace:
        todo = delay_compare.tasks(groups, laws, extra, delays, trace)
    else:
        todo = law_tasks(groups, laws, extra) if laws else [
            (g, c, o, m, v, {**e, **extra}) for g, c, o, m, v, e in tasks(groups)]
    out.mkdir(parents=True, exist_ok=True)  # a place that cannot be written fails before the runs
    t0 = time.perf_counter()
    rows = run_compare(todo, args.workers, progress=not getattr(args, "no_progress", False))
    wall = time.perf_counter() - t0
    tmp = out / ".compare.json.tmp"  # compare.json whole or not at all
    tmp.write_text(json.dumps({"wall_s": wall, "cores": os.cpu_count(), "laws": list(laws),
                               "set": extra, "rows": rows}, indent=1) + "\n")
    tmp.replace(out / "compare.json")
    if noise:
        return noise_compare.write(out, rows, wall)
    if delays or trace:
        dt = params.load_case("case1", extra).dt
        md = delay_compare.markdown(rows, dt, wall)
        (out / "compare.md").write_text("# Loop delay compared\n\n" + md)
        delay_compare.figure(rows, dt, out / "figures" / "delay.png")
        print(md)
        print(f"{len(rows)} runs in {wall:.1f} s; wrote {out / 'compare.json'}, "
              f"{out / 'compare.md'} and {out / 'figures'}")
        return 0
    md = law_markdown(rows, wall) if laws else markdown(rows, wall)
    (out / "compare.md").write_text(("# Compensation laws compared\n\n" if laws
                                     else "# Learners compared\n\n") + md)
    if laws:
        reversal_figure(out / "figures" / "reversal.png", laws, extra=extra)
    else:
        figures(rows, out / "figures")
    print(md)
    print(f"{len(rows)} runs in {wall:.1f} s; wrote {out / 'compare.json'}, {out / 'compare.md'} "
          f"and {out / 'figures'}")
    return 0
