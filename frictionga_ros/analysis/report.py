"""``frictionga report BAG --out DIR``: figures and summary of a recorded run, from its bag alone.

Reads the rosbag2 folder with rosbags, rebuilds the true trajectory from /ground_truth/*, the
learning history from /learner/best and the parameters from the bag's custom_data, and
writes DIR/summary.json (the schema of frictionga_ros.analysis.summary), DIR/summary.md and
DIR/figures/{tracking,learning}.png (like the paper's Figs 5-11).
"""
from __future__ import annotations

import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cdr, topics
from ..bagfile import BagError, metadata
from ..core import params
from ..core.ga import Best
from ..core.model import robot_record
from ..core.params import RENAMED, ParameterError, validate
from ..core.truth import desired_path, sample_index, task_path
from . import summary


@dataclass
class Recording:
    params: dict
    complete: bool
    t: np.ndarray  # s, samples 0..S
    x1: np.ndarray  # true, m
    f_n: np.ndarray  # true, N
    generations: list[dict]
    deviations: dict = None
    v: np.ndarray | None = None  # true end-effector velocity along x1, m/s
    f_t: np.ndarray | None = None  # true friction on the end effector, N
    versions: dict | None = None  # what recorded the run (custom_data frictionga.versions)
    u: np.ndarray | None = None  # the compensation applied over samples 0..S-1 (nan at S), N
    delays: np.ndarray | None = None  # each command's loop delay, s (nan: never arrived)
    commanded: np.ndarray | None = None  # the samples the controller commanded (read(commands))

    @property
    def samples(self) -> int:
        return len(self.t) - 1


def _sample(ns: int, dt: float) -> int:
    """The sample k a message's stamp (ns) names (core.truth: t = k * dt)."""
    try:
        return sample_index(ns, dt)
    except ValueError as exc:
        raise BagError(f"a ground-truth message's stamp names no sample: {exc}") from None


def read(path: str | Path, incomplete: bool = False, commands: bool = False) -> Recording:
    """The run in a bag folder; BagError for anything that is not a complete recording (with
    ``incomplete``, what an incomplete one holds, marked so). ``commands``: also which
    samples the controller commanded (``commanded``, for a replay)."""
    path = Path(path)
    files = _open(path)
    custom = metadata(path).get("custom_data") or {}
    if not isinstance(custom, dict):
        raise BagError(f"{path}: custom_data in metadata.yaml is not a mapping")
    names = topics.recorded_names(custom)  # row -> the name the bag holds it under
    recorded = _run_parameters(path, custom, _channels(path, files), names)
    complete = custom.get("frictionga.complete") == "true"
    if not complete and not incomplete:
        why = custom.get("frictionga.stopped") or "the run or its recorder stopped early"
        raise BagError(f"{path} is INCOMPLETE (frictionga.complete is not true: {why}); "
                       f"refusing to analyse it (--incomplete reads what it holds)")
    data = _analysed_messages(path, files, names, commands)
    held = len(data[topics.TRUE_JOINT_STATES.name])
    if complete and held < recorded.samples + 1:  # the mark is not what the bag holds
        if not incomplete:
            raise BagError(f"{path} is marked complete but holds {held} of its run's "
                           f"{recorded.samples + 1} samples: not a whole run; refusing to "
                           f"analyse it (--incomplete reads what it holds)")
        complete = False
    return _recording(recorded, complete, custom, data)


def _open(path: Path) -> list[Path]:
    """The storage files of a bag folder (its metadata.yaml's); BagError for a folder that
    is not a bag."""
    if not path.is_dir():
        raise BagError(f"{path} is not a rosbag2 bag folder")
    if not (path / "metadata.yaml").is_file():
        found = sorted(p.name for p in path.glob("*.mcap"))
        raise BagError(f"{path} has no metadata.yaml" + (
            f": the recording ({', '.join(found)}) is INCOMPLETE, its writer did not close it; "
            f"'frictionga reindex {path}' makes it readable" if found else ": not a rosbag2 bag"))
    info = metadata(path)
    files = [path / str(f) for f in info.get("relative_file_paths") or []]
    if info.get("storage_identifier", "mcap") != "mcap" or not files or not all(
            f.is_file() and f.suffix == ".mcap" for f in files):
        raise BagError(f"{path} cannot be read as a rosbag2 bag: its storage files "
                       f"({', '.join(f.name for f in files) or 'none'}) are not all MCAP files "
                       f"of the folder")
    return files


def _damaged(path: Path, exc: Exception) -> BagError:
    return BagError(f"{path} cannot be read as a rosbag2 bag: its storage file is damaged or "
                    f"truncated ({type(exc).__name__}: {exc})")


def _channels(path: Path, files: list[Path]) -> set[str]:
    """The topics the bag's storage files declare."""
    from mcap.reader import make_reader
    out = set()
    try:
        for f in files:
            with open(f, "rb") as stream:
                summary = make_reader(stream).get_summary()
                if summary is None:
                    raise ValueError("no summary (an unclosed file)")
                out |= {c.topic for c in summary.channels.values()}
    except Exception as exc:  # noqa: BLE001 - the mcap reader raises several types
        raise _damaged(path, exc) from None
    return out


_RECORD = struct.Struct("<BQ")  # an MCAP record's opcode and length
_MESSAGE = 0x05  # a Message record: channel id (u16), sequence, log and publish time, data
#: bytes no message of a per-sample stream reaches (the largest, /tf, is some 300): one beyond
#: it cannot be the graph's, and is counted as not decodable
PER_SAMPLE_MAX = 1 << 16


def _raw_messages(path: Path, files: list[Path], wanted: set[str], checked=(), bad=None):
    """(topic, CDR bytes) of every message of the ``wanted`` topics, in the order they were
    written; the messages of the ``checked`` topics larger than PER_SAMPLE_MAX are counted in
    ``bad`` (topic -> n). The chunks are found and decompressed by the mcap library; their
    records are walked here (the library parses every record of a chunk into an object, 2 us
    each, for a bag that holds three times more than the analysis reads)."""
    from mcap.reader import make_reader
    from mcap.records import Chunk
    from mcap.stream_reader import get_chunk_data_stream
    from mcap.data_stream import ReadDataStream
    try:
        for f in files:
            with open(f, "rb") as stream:
                summary = make_reader(stream).get_summary()
                ids = {i: c.topic for i, c in summary.channels.items() if c.topic in wanted}
                sizes = {i: c.topic for i, c in summary.channels.items() if c.topic in checked}
                for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    stream.seek(index.chunk_start_offset + 1 + 8)
                    data_stream, n = get_chunk_data_stream(Chunk.read(ReadDataStream(stream)))
                    data = data_stream.read(n)
                    i = 0
                    while i < n:
                        op, length = _RECORD.unpack_from(data, i)
                        body = i + 9
                        if op == _MESSAGE:
                            channel = data[body] | data[body + 1] << 8
                            topic = ids.get(channel)
                            if topic is not None:
                                yield topic, data[body + 22:body + length]
                            elif length - 22 > PER_SAMPLE_MAX and channel in sizes:
                                bad[sizes[channel]] = bad.get(sizes[channel], 0) + 1
                        i = body + length
    except Exception as exc:  # noqa: BLE001 - the mcap library and a damaged file raise many
        raise _damaged(path, exc) from None


def _run_parameters(path: Path, custom: dict, recorded_topics: set, names: dict):
    """The run's validated parameters (the plant's set in custom_data); BagError for a bag
    that is not the graph's recording or lacks them."""
    # (the arrivals of a delayed run's commands: bags before them have no such topic)
    missing = [names[t.name] for t in topics.COUNTED if names[t.name] not in recorded_topics
               and t is not topics.LOOP_DELAY]
    if missing:
        raise BagError(f"{path} is not a recording of the frictionga graph: missing topics "
                       + ", ".join(missing))
    if "frictionga.params" not in custom:
        raise BagError(f"{path} carries no frictionga.params in its metadata custom_data")
    senders = custom.get("frictionga.parameters_from")
    plant = str(custom.get("frictionga.namespace", "/")).rstrip("/") + "/plant"
    if senders is not None and plant not in senders.split(","):
        raise BagError(f"{path}: the plant's parameters are not in the bag (parameters "
                       f"from: {senders or 'no node'}), so its true friction is unknown")
    recorded = json.loads(custom["frictionga.params"])
    return validate({k: v for k, v in recorded.items() if k not in RENAMED})  # older bags


def _json_of(custom: dict, key: str, default: str):
    """custom_data[key] as JSON, or None when it is not JSON."""
    try:
        return json.loads(custom.get(key, default))
    except (TypeError, ValueError):
        return None


# how the analysis reads each row it takes, with the project's CDR coders (cdr.py): (stamp
# ns, the values it uses)
def _joint_state(raw):
    sec, nsec, _, _, pos, vel, _ = cdr.JOINT_STATE.decode(raw)
    return sec * 1_000_000_000 + nsec, (pos[0], pos[1], vel[0], vel[1])


def _wrench(raw):
    sec, nsec, _, force, _ = cdr.WRENCH.decode(raw)
    return sec * 1_000_000_000 + nsec, force


def _vector(raw):
    sec, nsec, _, vector, _ = cdr.VECTOR3.decode(raw)
    return sec * 1_000_000_000 + nsec, vector


def _stamp(raw):
    return cdr.stamp_ns(raw), ()


def _best(raw):
    return 0, cdr.float64_multi_array(raw)


DECODE = {topics.TRUE_JOINT_STATES.name: _joint_state, topics.TRUE_WRENCH.name: _wrench,
          topics.BEST.name: _best, topics.COMPENSATION.name: _wrench,
          topics.LOOP_DELAY.name: _vector, topics.JOINT_COMMAND.name: _stamp}


def _analysed_messages(path: Path, files: list[Path], names: dict,
                       commands: bool = False) -> dict[str, list]:
    """What the analysis reads, by topic-table row, as (stamp ns, values): the true
    trajectory, the learner's windows, the compensation applied, the commands' delays (and,
    ``commands``, the commands)."""
    rows = {names[t.name]: t.name for t in (topics.TRUE_JOINT_STATES, topics.TRUE_WRENCH,
                                            topics.BEST, topics.COMPENSATION,
                                            topics.LOOP_DELAY)
            + ((topics.JOINT_COMMAND,) if commands else ())}
    data: dict[str, list] = {name: [] for name in rows.values()}
    checked = {names[t.name] for t in topics.TABLE if t.per_sample} - set(rows)
    bad: dict[str, int] = {}
    try:
        for topic, raw in _raw_messages(path, files, set(rows), checked, bad):
            row = rows[topic]
            data[row].append(DECODE[row](raw))
    except (cdr.CdrError, ValueError, KeyError) as exc:
        raise BagError(f"{path}: a message cannot be read ({exc}); the bag is damaged") from None
    if not data[topics.TRUE_JOINT_STATES.name]:
        raise BagError(f"{path} holds no samples")
    data["undecodable"] = bad
    return data


def _recording(recorded, complete: bool, custom: dict, data: dict) -> Recording:
    """The Recording of the bag's messages and its custom_data."""
    deviations = _json_of(custom, "frictionga.deviations", "{}")
    if not isinstance(deviations, dict):
        deviations = {"unreadable": {"frictionga.deviations": 1}}
    if data.get("undecodable"):  # not the recorder's: it writes only messages that decode
        deviations = {**deviations, "undecodable_in_bag": dict(data["undecodable"])}
    made_by = _json_of(custom, "frictionga.versions", "null")
    if not (isinstance(made_by, dict) and all(isinstance(v, str) for v in made_by.values())):
        made_by = {"unrecorded": "the bag does not say which versions recorded it"}
    robot = robot_record(recorded)
    n = min(len(data[topics.TRUE_JOINT_STATES.name]), len(data[topics.TRUE_WRENCH.name]))
    gt = data[topics.TRUE_JOINT_STATES.name][:n]  # an incomplete bag may end between the two
    gw = data[topics.TRUE_WRENCH.name][:n]
    dt = float(recorded.dt)
    t = np.array([_sample(ns, dt) for ns, _ in gt], dtype=np.int64) * dt
    x1, v = task_path([q for _, q in gt], robot)
    # fitness -1: the learner has none (every learner but the GAs); the standard errors (a
    # bag of an older version has none) as the in-process run's history has them
    gens = [Best(int(d[0]), float(d[1]), float(d[2]),
                 float(d[3]) if d[3] >= 0.0 else float("nan"),
                 *((float(d[4]), float(d[5])) if len(d) == 6 else ())).as_dict()
            for _, d in data[topics.BEST.name] if len(d) in (4, 6)]
    return Recording(
        params=recorded.as_dict(), complete=complete, t=t, x1=x1,
        f_n=np.array([f[1] for _, f in gw]), generations=gens,
        deviations={k: n for k, n in deviations.items() if k != "unconfirmed"},
        v=v, f_t=np.array([f[0] for _, f in gw]), versions=made_by,
        u=_per_sample(data[topics.COMPENSATION.name], n, dt, 0),
        delays=(_per_sample(data[topics.LOOP_DELAY.name], n, dt, 0)
                if data[topics.LOOP_DELAY.name] else
                np.zeros(n) if not topics.delayed(recorded) else None),
        commanded=(np.isfinite(_per_sample(data[topics.JOINT_COMMAND.name], n, dt, None))
                   if topics.JOINT_COMMAND.name in data else None))


def _per_sample(msgs, n: int, dt: float, field: int | None) -> np.ndarray:
    """Value ``field`` (None: 0) of each (stamp ns, values) by its sample, over samples
    0..n-1 (u of /friction_compensation, the delay of /plant/loop_delay); nan where the bag
    has none (sample S, a command that never arrived, or an incomplete bag)."""
    out = np.full(n, np.nan)
    for ns, values in msgs:
        k = _sample(ns, dt)
        if 0 <= k < n:
            out[k] = 0.0 if field is None else values[field]
    return out


def warm_up(p) -> None:
    """The report's kernels (task_path, desired_path) compiled or loaded from numba's cache
    for a run of parameters ``p``: the launcher does it while the graph runs, so that the
    report after it does not wait for them (0.3 s)."""
    task_path(np.zeros((1, 4)), robot_record(p))
    desired_path(np.zeros(1), 0.0, 1.0)


def summarize(rec: Recording, wall_s: float = float("nan")) -> dict:
    p = rec.params
    x1d, x1d_dot = desired_path(rec.t, p["x1d_amplitude"], p["x1d_omega"])[:2]
    return summary.summarize(p, rec.generations, rec.x1, x1d, rec.f_n, wall_s, rec.samples,
                             v=rec.v, f_t=rec.f_t, made_by=rec.versions, x1d_dot=x1d_dot,
                             u=rec.u, delays=rec.delays)


def figures(rec: Recording, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = rec.params
    out.mkdir(parents=True, exist_ok=True)
    x1d = desired_path(rec.t, p["x1d_amplitude"], p["x1d_omega"])[0]
    title = f"{p['case']} (seed {p['seed']}): mu = {p['mu']}, sigma = {p['sigma']} N s/m"
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax[0].plot(rec.t, rec.x1, label="x1 (true)")
    ax[0].plot(rec.t, x1d, "k--", label="x1d (eq 23)")
    ax[0].set_ylabel("x1 [m]")
    ax[0].legend(loc="upper right")
    ax[0].set_title(title + " - tracking (cf. Figs 5-6)")
    # the error itself: where the compensation works, x1 and x1d lie on top of each other
    ax[1].plot(rec.t, (rec.x1 - x1d) * 1e3, lw=0.8, label="x1 - x1d (true)")
    learned = p["population"] * p["generations"] * p["dt"]
    if rec.t[-1] > learned:
        ax[1].axvspan(learned, rec.t[-1], color="0.9", label="holding (after the learning "
                                                                "period, eq 20)")
    ax[1].set_ylabel("position error [mm]")
    ax[1].legend(loc="upper right")
    ax[2].plot(rec.t[1:], np.abs(rec.f_n[1:]), label="|f_n| (true)")
    ax[2].axhline(p["f_n_desired"], color="k", ls="--", label="desired |f_n^d| (eq 24)")
    ax[2].set_ylabel("normal force [N]")
    ax[2].set_xlabel("t [s]")
    ax[2].legend(loc="upper right")
    fig.subplots_adjust(left=0.11, right=0.97, top=0.95, bottom=0.07, hspace=0.12)
    paths = [out / "tracking.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    if rec.generations:
        g = np.array([[d["gen"], d["mu"], d["sigma"], d["fitness"]] for d in rec.generations])
        fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
        for a, col, name, true in ((ax[0], 1, "mu_e", p["mu"]), (ax[1], 2, "sigma_e [N s/m]",
                                                                  p["sigma"])):
            a.plot(g[:, 0], g[:, col], "o-", ms=3, label=f"best-fit {name.split()[0]}")
            a.axhline(true, color="k", ls="--", label=f"true {name.split()[0][:-2]}")
            a.set_ylabel(name)
            a.legend(loc="upper right")
        ax[0].set_title(title + " - learning (cf. Figs 7-11)")
        ax[2].plot(g[:, 0], g[:, 3], "o-", ms=3, color="C2", label="best fitness (eq 19)")
        ax[2].set_ylabel("fitness")
        ax[2].set_xlabel("generation")
        ax[2].set_ylim(0, 1.05)
        ax[2].legend(loc="lower right")
        fig.subplots_adjust(left=0.11, right=0.97, top=0.94, bottom=0.08, hspace=0.12)
        paths.append(out / "learning.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def markdown(s: dict, figs: list[Path], rel: Path) -> str:
    case = params.safe_name(str(s["case"]))  # the bag's text goes into markdown as a plain name
    lines = [f"# Run summary: {case} (seed {s['seed']})", "", "```", summary.describe(s), "```", ""]
    lines += [f"![{f.stem}]({f.relative_to(rel)})" for f in figs]
    return "\n".join(lines) + "\n"


def main(args) -> int:
    rec = read(args.bag, getattr(args, "incomplete", False))  # every check before writing
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out} exists and is not a folder")
    if (out / "summary.json").exists() and not getattr(args, "force", False):
        raise ParameterError(f"--out {out} holds a report already (summary.json); choose another "
                             f"folder or pass --force to replace it")
    s = summarize(rec, getattr(args, "wall", float("nan")))
    if not rec.complete:
        s["complete"] = False  # not comparable with a complete run
    if rec.deviations:
        s["deviations"] = rec.deviations  # e.g. samples run degraded
        s["comparable"] = False
    out.mkdir(parents=True, exist_ok=True)
    figs = [] if getattr(args, "no_figures", False) else figures(rec, out / "figures")
    (out / "summary.md").write_text(markdown(s, figs, out))
    summary.write(out / "summary.json", s)  # last: a report is whole once it is there
    print(summary.describe(s))
    if rec.deviations:
        print(f"NOT COMPARABLE with an undisturbed run: the run deviated from the lock-step "
              f"({json.dumps(rec.deviations, sort_keys=True)})")
    if not rec.complete:
        print(f"INCOMPLETE: {args.bag} is not a complete run ({rec.samples} samples); its "
              f"numbers are not comparable with a complete run's")
    written = ", ".join(str(f) for f in figs) if figs else "no figures"
    print(f"wrote {out / 'summary.json'}, {out / 'summary.md'} and {written}")
    return 0
