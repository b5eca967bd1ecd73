"""A process that imports the nodes and loads their numba kernels once, then forks each node
of a run from itself, so that a graph's start-up pays for them once rather than in every
node (measured: about 1 s of CPU per node process on the 2-core machine, most of it numba's
import and its kernels' loading; four nodes started together share the two cores).

launch/procs.py starts it (``python -m frictionga_ros.nodes.zygote``) for the nodes it runs,
``frictionga run`` before anything else (launch/forked.py, ``early``: it loads while the run is
checked), and speaks to it over its stdin and stdout, one JSON object a line:

- in: ``{"argv": [...], "env": {...}, "log": PATH, "cwd": PATH}``: fork
  ``argv[0]``'s node (``frictionga_ros.nodes.<its name>:main``: the plant, controller,
  learner, recorder or player) with that environment, its stdout and stderr appended to
  ``log``, in a session of its own; ``{"log": PATH}`` alone: the zygote's own stderr (what
  it wrote so far, and from now on) to ``log`` (a zygote started before the run's folder was
  known writes to a temporary file until then);
- out: ``{"ready": true}`` once the modules and kernels are loaded (``{"ready": false,
  "why": ...}`` and exit 1 if they cannot be: the caller then starts its processes itself);
  ``{"pid": N}`` for each start; ``{"exit": N, "status": S}`` when node N ended (S as
  subprocess reports it: negative for a signal).

A forked node is the node its executable runs, from the same code: only the imports and the
kernels' loading were done before the fork (its "after process start" counts from the fork;
``python -m benchmarks graph`` times a graph from the zygote's start). With stdin closed the
zygote ends once its nodes have; it dies with its parent as the nodes do
(FRICTIONGA_DIE_WITH_PARENT), and they then with it.
"""
from __future__ import annotations

import gc
import importlib
import json
import os
import select
import sys
import time
import traceback

from .. import derived
from ..core import controller as core_controller
from ..core import params
from ..core import plant as core_plant
from ..core.compensation import CompensationLaw
from ..core.registry import make_learner
from . import controller, learner, plant, player, recorder  # noqa: F401 - preloaded
from .process import die_with_parent, name_process


def _preload() -> None:
    """The kernels loaded (the node modules are imported with this one) by the warm-ups the
    nodes call before the lock-step, for case 1. What a node needs beyond them (another
    plant, learner or law) its own warm-up loads, as in a node started on its own."""
    p = params.load_case("case1")
    core_plant.warm_up(p)
    core_controller.warm_up(p)
    CompensationLaw(p).warm_up()
    make_learner(p).warm_up()
    derived.warm_up()


def _child(request: dict, zygote: int) -> None:
    """In the forked process: the node's session, files and environment (dying with the
    zygote ``zygote`` if it asks for that, at once: it may be gone already), then its main."""
    try:
        os.setsid()
        log = os.open(request["log"], os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.closerange(3, os.sysconf("SC_OPEN_MAX"))
        os.environ.clear()
        os.environ.update(request["env"])
        die_with_parent(zygote)
        os.chdir(request["cwd"])
        argv = list(request["argv"])
        sys.argv = argv
        name_process(os.path.basename(argv[0]))
        module = importlib.import_module(f"frictionga_ros.nodes.{os.path.basename(argv[0])}")
        module.main(argv)
        status = 0
    except SystemExit as exc:
        status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except BaseException:  # noqa: BLE001 - the child must never return into the zygote
        traceback.print_exc()
        status = 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError, AttributeError):
                pass
    os._exit(status)


def _log_to(path: str) -> None:
    """The zygote's stderr (a temporary file until now) copied to ``path`` and from now on
    appended there."""
    sys.stderr.flush()
    log = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.lseek(2, 0, os.SEEK_SET)
        while chunk := os.read(2, 65536):
            os.write(log, chunk)
    except OSError:  # not a file it can read back (a pipe, a terminal): only what comes
        pass
    os.dup2(log, 2)
    os.close(log)


def _say(obj: dict) -> None:
    try:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()
    except (BrokenPipeError, ValueError):  # the caller is gone: the nodes are still reaped
        pass


def main() -> int:
    die_with_parent()
    try:
        _preload()
    except Exception as exc:  # noqa: BLE001 - the caller starts its processes itself
        _say({"ready": False, "why": f"{type(exc).__name__}: {exc}"})
        return 1
    gc.collect()
    gc.freeze()  # what the nodes share stays out of their collectors' way (and unwritten)
    _say({"ready": True})
    children: set[int] = set()
    zygote = os.getpid()
    stdin = sys.stdin.buffer
    open_input = True
    pending = b""
    while open_input or children:
        if open_input:
            ready, _, _ = select.select([stdin], [], [], 0.02)
            if ready:
                chunk = os.read(stdin.fileno(), 65536)
                if not chunk:
                    open_input = False
                pending += chunk
                while b"\n" in pending:
                    line, pending = pending.split(b"\n", 1)
                    request = json.loads(line)
                    if "argv" not in request:
                        _log_to(request["log"])
                        continue
                    sys.stdout.flush()
                    sys.stderr.flush()
                    pid = os.fork()
                    if pid == 0:
                        _child(request, zygote)
                    children.add(pid)
                    _say({"pid": pid})
        else:
            time.sleep(0.02)
        while children:
            try:
                pid, status = os.waitpid(-1, os.WNOHANG)
            except ChildProcessError:
                children.clear()
                break
            if pid == 0:
                break
            children.discard(pid)
            _say({"exit": pid, "status": os.waitstatus_to_exitcode(status)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
