"""What a node's process does before and beside rclpy: real-time scheduling, the Fast DDS
profile, dying with the parent (all before rclpy.init, whose threads inherit them), the
executor, and the process's age and sleeps. nodes/runtime.py runs the process's life."""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import time
import xml.etree.ElementTree as ET

from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from .. import topics
from ..core import params

#: the Fast DDS profile a node loads for itself when the user gave none (config/)
WRITER_PROFILE = "fastdds_writers.xml"
#: Fast DDS's writers' heartbeat period (s) where no profile in force sets one
DDS_HEARTBEAT = 3.0
PR_SET_PDEATHSIG = 1  # prctl(2)
PR_SET_NAME = 15
_IMPORTED = time.monotonic()


def process_age() -> float:
    """Wall seconds since this process started (Linux: from /proc; elsewhere since this
    module was imported); for a node forked by nodes/zygote.py, since the fork (its imports
    and kernels were loaded before it)."""
    try:
        start = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        uptime = float(open("/proc/uptime").read().split()[0])
        return uptime - start / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _IMPORTED


def sleep_until(due: float) -> float:
    """Sleep until the monotonic time ``due`` (s); how long that was ahead (negative: late)."""
    delay = due - time.monotonic()
    if delay > 0.0:
        time.sleep(delay)
    return delay


def make_executor():
    """rclpy's EventsExecutor (measured: about twice the lock-step rate of the
    SingleThreadedExecutor at half the CPU, docs/benchmarks.md); FRICTIONGA_EXECUTOR=single
    selects the SingleThreadedExecutor."""
    if os.environ.get("FRICTIONGA_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor()
    return EventsExecutor()


def die_with_parent(parent: int | None = None) -> None:
    """With FRICTIONGA_DIE_WITH_PARENT=1 (the launcher sets it), a SIGTERM when the process
    that started the node dies, however it dies (SIGKILL included): no node outlives its
    run. ``parent``: the pid the process was started by, where it is known (a fork: the
    zygote's), so that a parent already gone is seen too. Linux only (prctl
    PR_SET_PDEATHSIG); elsewhere nothing."""
    if os.environ.get("FRICTIONGA_DIE_WITH_PARENT") != "1" or not sys.platform.startswith("linux"):
        return
    parent = os.getppid() if parent is None else parent
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        signal.raise_signal(signal.SIGTERM)


def real_time_scheduling(name: str) -> None:
    """``FRICTIONGA_SCHED_FIFO=P`` (1-98): the lock-step nodes (plant, controller, learner;
    not the recorder, which is outside the lock-step and must not take their cores) run under
    Linux's SCHED_FIFO at priority P, set before rclpy starts its threads (they inherit it).
    Needs CAP_SYS_NICE (root) or an rtprio limit (ulimit -r). ValueError says what is wrong."""
    raw = os.environ.get("FRICTIONGA_SCHED_FIFO", "").strip()
    if not raw or name == "recorder":
        return
    try:
        prio = int(raw)
    except ValueError:
        prio = 0
    if not 1 <= prio <= 98:
        raise ValueError(f"FRICTIONGA_SCHED_FIFO={raw!r}: a SCHED_FIFO priority 1-98 is "
                         f"expected (unset: the default scheduler)")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except (OSError, AttributeError) as exc:
        raise ValueError(f"FRICTIONGA_SCHED_FIFO={prio}: cannot run under SCHED_FIFO "
                         f"({getattr(exc, 'strerror', None) or exc}): it needs CAP_SYS_NICE "
                         f"(root) or an rtprio limit (ulimit -r {prio})") from None


def transport_profile() -> str:
    """Point Fast DDS at config/fastdds_writers.xml (writers' heartbeat 100 ms) unless a
    profile is set already (FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE,
    as the launcher sets its own), another RMW is chosen, or FRICTIONGA_TRANSPORT_PROFILE=none;
    before rclpy.init, which is when Fast DDS reads it. Returns the profile in force ("" for
    Fast DDS's defaults)."""
    env = os.environ
    given = profile_in_force()
    if given:
        return given
    if env.get("FRICTIONGA_TRANSPORT_PROFILE", "").lower() == "none" or \
            env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return ""
    try:
        path = params.config_dir() / WRITER_PROFILE
    except params.ParameterError:
        return ""
    if not path.is_file():
        return ""
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)
    return str(path)


def profile_in_force() -> str:
    """The Fast DDS profile file this process runs with ("" for Fast DDS's defaults): the
    user's, the launcher's, or the one :func:`transport_profile` set."""
    env = os.environ
    return (env.get("FASTRTPS_DEFAULT_PROFILES_FILE")
            or env.get("FASTDDS_DEFAULT_PROFILES_FILE") or "")


def heartbeat_period(profile: str) -> float:
    """The heartbeat period (s) of the default data_writer profile in the Fast DDS profile
    file ``profile`` (:func:`profile_in_force`); Fast DDS's own 3 s where none is in force,
    the file cannot be read or sets none. A reader acknowledges what it received in answer to
    a writer's heartbeat, so this is how long a process must outlive the last message it
    took for that message to count as delivered."""
    if not profile:
        return DDS_HEARTBEAT
    try:
        root = ET.parse(profile).getroot()
    except (OSError, ET.ParseError):
        return DDS_HEARTBEAT
    local = {el: el.tag.rsplit("}", 1)[-1] for el in root.iter()}
    for writer in (el for el, tag in local.items() if tag == "data_writer"):
        if writer.get("is_default_profile") != "true":
            continue
        for period in (el for el in writer.iter() if local.get(el) == "heartbeatPeriod"):
            parts = {local.get(el): el.text for el in period}
            try:
                return float(parts.get("sec") or 0) + float(parts.get("nanosec") or 0) * 1e-9
            except ValueError:
                return DDS_HEARTBEAT
    return DDS_HEARTBEAT


def name_process(name: str) -> None:
    """The process's name as ps, top and pkill show it (Linux: prctl PR_SET_NAME, 15
    bytes): a node forked from the zygote is called by its node's name, not "python"."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_NAME, name.encode()[:15], 0, 0, 0)
    except (OSError, AttributeError):
        pass


def usage(name: str, doc: str) -> str:
    """A node's --help: what it is (its module docstring's first paragraph), how to start it,
    the topics it publishes and takes, and the parameters it declares."""
    lines = [f"usage: {name} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE] "
             f"[-r __ns:=/NS] ...]", "", doc.strip().split("\n\n")[0], "",
             f"ros2 run frictionga_ros {name} --ros-args --params-file config/case1.yaml"]
    pubs = [t for t in topics.TABLE if name in t.publisher or t.publisher == "every node"]
    subs = [t for t in topics.TABLE if name in t.subscribers]
    for what, rows in (("publishes", pubs), ("subscribes", subs)):
        if rows:
            lines += ["", f"{what}:"] + [f"  {t.default}  ({t.type})" for t in rows]
    lines += ["", "parameters (-p NAME:=VALUE; every row: frictionga params):"]
    for spec in params.rows(name):
        lines.append(f"  {spec.name} = {spec.default!r}: {spec.description} "
                     f"({spec.accepts()})")
    return "\n".join(lines)
