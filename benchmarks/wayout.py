"""The way out of the nodes, run after run: ``--repeat`` rounds of ``--graphs`` whole
``scripts/run_case.sh case1`` runs at once (each in its own domain; ``--samples`` each, default
the case's 5,000), each node's exit status and whether its hang bound ended it (its stacks in the
node's log: a hung executor, flush or way out). Prints the counts and each round's wall time.

``--spy S``: a node still running S s after the first node of its graph ended is caught
where it is: ``py-spy dump --native`` (the Python threads' stacks with their C frames; py-spy
from PyPI, if there), ``gdb``'s backtrace of every thread (the DDS threads too; if gdb is on
PATH) and each thread's kernel wait channel, into ``--keep DIR``/round<i>-g<j>-<node>.txt,
before its hang bound ends it. That is how a hang in rcl's node teardown is seen from outside."""
from __future__ import annotations

import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from .teardown import gdb_threads

#: the hang bound's header (nodes/runtime.py, bound: faulthandler's), as the node logs hold it
FIRED = ("Timeout (",)
NODES = ("plant", "controller", "learner", "recorder")


def _children(pid: int) -> dict[int, str]:
    """The node processes ``pid`` started: pid -> node name (their script in argv)."""
    found = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
            state, ppid = text.rsplit(")", 1)[1].split()[:2]
            if int(ppid) != pid or state == "Z":  # a zombie has ended
                continue
            argv = (stat.parent / "cmdline").read_bytes().split(b"\0")[:2]
        except (OSError, ValueError, IndexError):
            continue
        names = [Path(a.decode(errors="replace")).name for a in argv]  # python, script
        for name in names:
            if name in NODES:
                found[int(stat.parent.name)] = name
    return found


def _catch(pid: int, name: str, waited: float) -> str:
    """What ``pid`` is doing: py-spy's native dump, gdb's backtrace of every thread and each
    thread's wait channel."""
    lines = [f"# {name} (pid {pid}) still running {waited:.1f} s after the first node of "
             f"its graph ended"]
    spy = shutil.which("py-spy", path=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    if spy:
        done = subprocess.run([spy, "dump", "--native", "--pid", str(pid)],
                              capture_output=True, text=True, timeout=60)
        lines += [done.stdout, done.stderr]
    else:
        lines.append("(py-spy is not on PATH: `pip install py-spy` for the Python stacks)")
    lines.append(gdb_threads(pid) or "(no gdb backtrace: gdb is not on PATH or could not attach)")
    for task in sorted(Path(f"/proc/{pid}/task").glob("*")):
        try:
            comm = (task / "comm").read_text().strip()
            wchan = (task / "wchan").read_text().strip()
            syscall = (task / "syscall").read_text().split()[0]
        except OSError:
            continue
        lines.append(f"thread {task.name} {comm}: wchan {wchan}, syscall {syscall}")
    return "\n".join(lines) + "\n"


@dataclass
class _Run:
    """One run_case.sh of a round: its process, the node processes seen, when the first of
    them ended, the ones caught."""
    j: int
    out: Path
    proc: subprocess.Popen
    seen: dict = field(default_factory=dict)
    first_end: float | None = None
    spied: set = field(default_factory=set)


def _round(script: Path, tmp: Path, i: int, graphs: int, extra: list[str], spy: float,
           keep: Path | None) -> tuple[list, list, list]:
    runs = [_Run(j, tmp / f"round{i}-g{j}", subprocess.Popen(
        [str(script), "case1", str(tmp / f"round{i}-g{j}"), str(j), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)) for j in range(graphs)]
    caught = []
    deadline = time.monotonic() + 600
    while any(r.proc.poll() is None for r in runs) and time.monotonic() < deadline:
        time.sleep(0.25)
        now = time.monotonic()
        for r in runs:
            if r.proc.poll() is not None:
                continue
            alive = _children(r.proc.pid)
            r.seen.update(alive)
            if r.first_end is None and set(r.seen) - set(alive):
                r.first_end = now
            if not spy or r.first_end is None or now - r.first_end <= spy:
                continue
            for pid, name in alive.items():
                if pid in r.spied:
                    continue
                r.spied.add(pid)
                text = _catch(pid, name, now - r.first_end)
                caught.append((i, r.j, name))
                if keep is not None:
                    keep.mkdir(parents=True, exist_ok=True)
                    (keep / f"round{i}-g{r.j}-{name}.txt").write_text(text)
    failed, fired = [], []
    for r in runs:
        try:
            _, err = r.proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            r.proc.kill()
            _, err = r.proc.communicate()
        if r.proc.returncode:
            failed.append((i, r.j, r.proc.returncode, err.strip().splitlines()[-1:]))
        for log in sorted((r.out / "logs").glob("*.log")):
            if any(f in log.read_text(errors="replace") for f in FIRED):
                fired.append((i, r.j, log.stem))
                if keep is not None:
                    keep.mkdir(parents=True, exist_ok=True)
                    shutil.copy(log, keep / f"round{i}-g{r.j}-{log.stem}.log")
    return failed, fired, caught


def main(args) -> int:
    script = Path(__file__).resolve().parents[1] / "scripts" / "run_case.sh"
    extra = ["--", "-p", f"duration:={args.samples * 0.002:.3f}"] if args.samples else []
    keep = Path(args.keep) if args.keep else None
    walls, failed, fired, caught = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            t0 = time.monotonic()
            f, w, c = _round(script, Path(tmp), i, args.graphs, extra, args.spy, keep)
            walls.append(time.monotonic() - t0)
            failed += f
            fired += w
            caught += c
            for run in Path(tmp).glob(f"round{i}-g*"):
                shutil.rmtree(run, ignore_errors=True)
    nodes = len(NODES) * args.graphs * args.repeat
    print(f"{args.repeat} rounds of {args.graphs} run_case.sh case1 at once ({nodes} node "
          f"exits): {len(failed)} failed, the hang bound ended {len(fired)} node(s), "
          f"{len(caught)} caught still running {args.spy:g} s after their graph's first "
          f"node ended; wall per round {min(walls):.1f}-{max(walls):.1f} s "
          f"(median {statistics.median(walls):.1f})")
    for i, j, code, line in failed:
        print(f"  round {i} graph {j}: exit {code}: {' '.join(line)}")
    for i, j, node in fired:
        print(f"  round {i} graph {j}: the hang bound ended {node}")
    for i, j, node in caught:
        print(f"  round {i} graph {j}: {node} caught" + (f" (in {keep})" if keep else ""))
    return 1 if failed or fired else 0
