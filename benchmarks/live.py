"""``python -m benchmarks graph --live``: the recorded graph (case 1) with and without the live
view, runs alternated ``--repeat`` times: no viewer; the viewer with no client (it then
subscribes only the latched rows); the viewer with a client subscribed to every channel and
reading, in this process (what Foxglove does). Samples per second of
each run (the plant's "run complete" line), the median of each kind, the spread of the runs
without the view (the noise of one run), and what the reading client received."""
from __future__ import annotations

import re
import statistics
import tempfile
import threading
from pathlib import Path
from types import SimpleNamespace

from frictionga_ros import topics
from frictionga_ros.core import params
from benchmarks.foxglove_client import Client
from frictionga_ros.launch.launcher import start_viewer
from frictionga_ros.launch.procs import Domain, Procs, loopback_env, start_graph

TIMEOUT = 300.0
KINDS = ("no view", "view, no client", "view + reading client")


def _run(kind: str, samples: int, logdir: Path) -> tuple[float, int]:
    """(samples/s, messages the client received) of one recorded run of ``kind``."""
    cfg = params.config_dir() / "case1.yaml"
    args = [f"duration:={samples * 0.002:.3f}"]
    got: list = []
    domain = Domain()  # the launcher's environment: a private domain, the loopback profile
    with Procs(logdir, loopback_env(domain.env()), own_domain=False) as procs:
        reader = None
        if kind != "no view":
            url, _ = start_viewer(lambda _text: None, procs, cfg,
                                  SimpleNamespace(live_port=0, live_wait=0.0), [])
            if kind == "view + reading client":
                args.append("wait_for_viewer:=true")
                client = Client(url, channels_expected=len(topics.TABLE))
                client.subscribe(*client.channels)
                reader = threading.Thread(target=lambda: got.extend(client.messages(60.0)),
                                          daemon=True)
                reader.start()
        start_graph(procs, cfg, *args, bag=logdir / "bag")
        status = procs.wait(TIMEOUT, names=["recorder", "learner", "controller", "plant"])
        m = re.search(r"run complete: (\d+) samples .* in ([\d.]+) s wall", procs.log("plant"))
        if not m or any(status.values()):
            raise RuntimeError(f"{kind}: the graph failed: {status}\n{procs.log('plant')}")
    domain.release()
    if reader is not None:
        reader.join(timeout=60)
    return int(m.group(1)) / float(m.group(2)), len(got)


def main(args) -> int:
    samples = args.samples or params.load_case("case1").samples
    rates: dict[str, list[float]] = {k: [] for k in KINDS}
    received = []
    with tempfile.TemporaryDirectory(prefix="frictionga-bench-live-") as tmp:
        for i in range(args.repeat):
            for kind in KINDS:
                rate, n = _run(kind, samples, Path(tmp) / f"{i}_{KINDS.index(kind)}")
                rates[kind].append(rate)
                if kind == KINDS[2]:
                    received.append(n)
                print(f"  run {i + 1}, {kind}: {rate:.0f} samples/s", flush=True)
    base = rates[KINDS[0]]
    print(f"case 1, {samples} samples, recorded, {args.repeat} runs of each (real time is 500 "
          f"samples/s):")
    for kind in KINDS:
        med = statistics.median(rates[kind])
        print(f"  {kind:24s} median {med:5.0f} samples/s ({med / statistics.median(base):.0%} "
              f"of no view), runs {min(rates[kind]):.0f}-{max(rates[kind]):.0f}")
    print(f"  the noise of one run without the view: {min(base):.0f}-{max(base):.0f} samples/s "
          f"({(max(base) - min(base)) / statistics.median(base):.0%} of its median)")
    print(f"  the reading client received {min(received)}-{max(received)} messages a run")
    return 0
