"""The way out of the nodes, run after run: ``--repeat`` whole ``scripts/run_case.sh case1``
runs back to back (``--samples`` each, default the case's 5,000), each node's exit status and
whether its watchdog ended it (its line in the node's log: a hung executor, flush or way
out). Prints the counts and each run's wall time."""
from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
from pathlib import Path

#: the watchdog's lines (runtime.bound), as the node logs hold them
FIRED = ("did not finish within", "the executor did not run for")


def main(args) -> int:
    script = Path(__file__).resolve().parents[1] / "scripts" / "run_case.sh"
    extra = ["--", "-p", f"duration:={args.samples * 0.002:.3f}"] if args.samples else []
    walls, failed, fired = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeat):
            out = Path(tmp) / f"run{i}"
            t0 = time.monotonic()
            done = subprocess.run([str(script), "case1", str(out), "0", *extra],
                                  capture_output=True, text=True, timeout=600)
            walls.append(time.monotonic() - t0)
            if done.returncode:
                failed.append((i, done.returncode, done.stderr.strip().splitlines()[-1:]))
            for log in sorted((out / "logs").glob("*.log")):
                if any(f in log.read_text(errors="replace") for f in FIRED):
                    fired.append((i, log.stem))
    nodes = 4 * args.repeat
    print(f"{args.repeat} runs of run_case.sh case1 back to back ({nodes} node exits): "
          f"{len(failed)} failed, the watchdog ended {len(fired)} node(s); wall per run "
          f"{min(walls):.1f}-{max(walls):.1f} s (median {statistics.median(walls):.1f})")
    for i, code, line in failed:
        print(f"  run {i}: exit {code}: {' '.join(line)}")
    for i, node in fired:
        print(f"  run {i}: the watchdog ended {node}")
    return 1 if failed or fired else 0
