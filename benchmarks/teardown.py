"""A node's way out under discovery traffic, cycle after cycle (docs/faults.md).

``--way exit`` (the nodes' way out, nodes/runtime.py): each cycle ``--workers`` fresh
processes make the node below, publish, and end with ``os._exit`` at the same instant; a
process still there ``LIMIT`` s after it said it exits is caught. ``--way destroy``: the
reproducer of the hang the nodes' earlier way out met in rcl's node destruction:

``--workers`` processes in one private domain each loop ``--repeat`` times: rclpy.init, a node
with four publishers and four subscriptions on topics the others share (reliable, transient
local), 0.9 s of publishing, then ``destroy_node`` at the same instant as the others (so that
each destroys its participant while the others' endpoints are going away), then
rclpy.shutdown. Prints the destroy_node times; a worker still in destroy_node after
``LIMIT`` s is caught: the CPU its main thread spends in the next 2 s (user and system), gdb's
frames of that thread and of any thread inside a participant listener callback (if gdb is on
PATH), then it is killed and the others go on.
"""
from __future__ import annotations

import os
import re
import selectors
import shutil
import statistics
import subprocess
import sys
import time

from frictionga_ros.launch.procs import Domain, loopback_env

LIMIT = 5.0  # s in destroy_node before a worker is taken as stuck
PERIOD = 1.5  # s a cycle
TOPICS = 4


def worker(index: int, cycles: int, t0: float, way: str = "destroy") -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    msg = Float64MultiArray(data=[1.0] * 10)
    for cycle in range(cycles):
        start = t0 + cycle * PERIOD
        while time.time() < start:
            time.sleep(0.005)
        rclpy.init()
        node = rclpy.create_node(f"teardown{index}")
        pubs = [node.create_publisher(Float64MultiArray, f"/teardown{k}", qos)
                for k in range(TOPICS)]
        for k in range(TOPICS):
            node.create_subscription(Float64MultiArray, f"/teardown{k}", lambda m: None, qos)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while time.time() < start + 0.6 * PERIOD:
            for p in pubs:
                p.publish(msg)
            executor.spin_once(timeout_sec=0.002)
        if way == "exit":  # runtime._way_out: nothing destroyed, the process ends
            print(f"exiting {cycle} {time.monotonic():.6f}", flush=True)
            os._exit(0)
        executor.shutdown()
        del executor
        print(f"destroying {cycle}", flush=True)
        t = time.monotonic()
        node.destroy_node()
        print(f"destroyed {cycle} {time.monotonic() - t:.4f}", flush=True)
        rclpy.shutdown()


def _main_thread_cpu(pid: int) -> tuple[float, float]:
    """User and system CPU seconds of ``pid``'s main thread so far."""
    fields = open(f"/proc/{pid}/task/{pid}/stat").read().rsplit(")", 1)[1].split()
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


def _frames(text: str) -> list[str]:
    """The function names of gdb's frames in one thread's backtrace."""
    out = []
    for line in text.splitlines():
        m = re.match(r"#\d+\s+(?:0x[0-9a-f]+ in )?([^\s(]+(?:\([^)]*\))?)", line)
        if m and any(k in line for k in ("eprosima", "rmw", "rcl")):
            out.append("::".join(re.sub(r"\(.*", "", m.group(1)).split("::")[-2:]))
    return out


def gdb_threads(pid: int) -> str | None:
    """gdb's backtrace of every thread of ``pid`` (the DDS threads' C frames too); None when
    gdb is not on PATH or could not attach. gdb runs with PATH only (the venv's Python
    variables are not its own)."""
    if not shutil.which("gdb"):
        return None
    dump = subprocess.run(["gdb", "-p", str(pid), "-batch", "-nx", "-ex", "thread apply all bt"],
                          capture_output=True, text=True, timeout=120,
                          env={"PATH": os.environ.get("PATH", "/usr/bin:/bin")}).stdout
    return dump if "\nThread " in dump else None


def catch(pid: int) -> list[str]:
    """What a stuck worker is doing, in a few lines."""
    try:
        u0, s0 = _main_thread_cpu(pid)
        time.sleep(2.0)
        u1, s1 = _main_thread_cpu(pid)
    except OSError:
        return ["(it ended meanwhile)"]
    lines = [f"main thread in 2 s: {u1 - u0:.2f} s user CPU, {s1 - s0:.2f} s system CPU"]
    dump = gdb_threads(pid)
    if dump is None:
        return lines + ["(no frames: gdb is not on PATH or could not attach)"]
    for thread in re.split(r"\n(?=Thread \d+ )", dump):
        head = thread.split("\n", 1)[0]
        frames = _frames(thread)
        main = f"(LWP {pid})" in head
        if main or any("ParticipantListener" in f for f in frames):
            comm = re.search(r'"([^"]*)"', head)
            label = "main thread" if main else f"thread {comm.group(1) if comm else head}"
            lines.append(f"{label}: " + " <- ".join(frames[:6]))
    return lines


def say_stuck(stuck: list) -> None:
    """What each stuck worker was doing (catch's lines)."""
    for pid, lines in stuck:
        print(f"  worker pid {pid}:")
        for line in lines:
            print(f"    {line}")


def exits(workers: int, cycles: int) -> int:
    """``--way exit``: each cycle, ``workers`` fresh processes in one domain publish and end
    with os._exit together; (each process's time from "exiting" to its end, the ones stuck)."""
    domain = Domain()
    env = loopback_env(domain.env())
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    times, stuck, failed = [], [], 0
    try:
        for cycle in range(cycles):
            t0 = time.time() + 2.0  # time to start (imports, rclpy)
            procs = [subprocess.Popen([sys.executable, "-m", "benchmarks.teardown", str(i), "1",
                                       repr(t0), "exit"], stdout=subprocess.PIPE, text=True,
                                      env=env, cwd=root) for i in range(workers)]
            for p in procs:
                line = p.stdout.readline()  # "exiting 0 T" or "" (it failed first)
                try:
                    p.wait(timeout=LIMIT + 30)
                except subprocess.TimeoutExpired:
                    stuck.append((p.pid, catch(p.pid)))
                    p.kill()
                    p.wait()
                    continue
                ended = time.monotonic()
                if not line.startswith("exiting") or p.returncode != 0:
                    failed += 1
                    continue
                times.append(max(0.0, ended - float(line.split()[2])))
    finally:
        domain.release()
    spread = (f"median {statistics.median(times) * 1e3:.0f} ms, max {max(times):.2f} s "
              f"(from its line to the benchmark seeing it end)" if times else "none ended")
    print(f"{len(times)} processes ended by os._exit ({workers} workers x {cycles} cycles at "
          f"once): {spread}; {failed} failed; {len(stuck)} still there {LIMIT + 30:g} s after")
    say_stuck(stuck)
    return 1 if stuck or failed else 0


def main(args) -> int:
    workers, cycles = args.workers, args.repeat
    if getattr(args, "way", "destroy") == "exit":
        return exits(workers, cycles)
    domain = Domain()
    env = loopback_env(domain.env())
    t0 = time.time() + 3.0
    procs = [subprocess.Popen([sys.executable, "-m", "benchmarks.teardown", str(i), str(cycles),
                               repr(t0)], stdout=subprocess.PIPE, text=True, env=env,
                              cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
             for i in range(workers)]
    sel = selectors.DefaultSelector()
    for p in procs:
        os.set_blocking(p.stdout.fileno(), False)
        sel.register(p.stdout, selectors.EVENT_READ, p)
    buffers = {p.pid: "" for p in procs}
    destroying: dict[int, float] = {}
    times, stuck = [], []
    try:
        while any(p.poll() is None for p in procs):
            for key, _ in sel.select(timeout=0.2):
                p = key.data
                buffers[p.pid] += p.stdout.read() or ""
                *lines, buffers[p.pid] = buffers[p.pid].split("\n")
                for line in lines:
                    if line.startswith("destroying"):
                        destroying[p.pid] = time.monotonic()
                    elif line.startswith("destroyed"):
                        destroying.pop(p.pid, None)
                        times.append(float(line.split()[2]))
            for pid, since in list(destroying.items()):
                if time.monotonic() - since > LIMIT:
                    stuck.append((pid, catch(pid)))
                    os.kill(pid, 9)
                    destroying.pop(pid)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
        domain.release()
    spread = (f"median {statistics.median(times) * 1e3:.0f} ms, max {max(times):.2f} s"
              if times else "none returned")
    print(f"{len(times)} destroy_node calls returned ({workers} workers x {cycles} cycles at "
          f"once): {spread}; {len(stuck)} stuck in destroy_node for more than {LIMIT:g} s")
    say_stuck(stuck)
    return 1 if stuck else 0


if __name__ == "__main__":
    worker(int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]), *sys.argv[4:5])
