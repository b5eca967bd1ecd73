"""What the nodes and the analysis share about a rosbag2 bag folder, without ROS: its
metadata.yaml, the writer that makes one (:class:`BagWriter`: the recorder's and reindex's),
the error that names what is wrong with a bag, the versions a recording states it was
made with (custom data ``frictionga.versions``; summary.json's ``versions``), and the
definitions of the graph's message types as a bag's schemas hold them.

The CDR coders both need are :mod:`frictionga_ros.cdr`.
"""
from __future__ import annotations

import json
from functools import cache
from importlib import metadata as _dist
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer
from rosbags.rosbag2.metadata import dump_qos_v9

from . import topics
from .core.params import InputError, read_yaml

#: the packages whose versions a recording and a summary state: what their numbers depend on
VERSIONED = ("frictionga_ros", "numpy", "numba", "llvmlite", "mujoco", "rclpy")


#: the graph's message types' definitions (ros2msg, with the types they use) and RIHS01 hashes
#: as rosbags' Jazzy type store generates them, stored: building that store takes 0.1-0.3 s,
#: which the recorder's start would otherwise wait for (test_bag checks they are rosbags'
#: own; :func:`write_definitions` makes the file again)
DEFINITIONS = Path(__file__).with_name("msgdefs.json")


@cache
def definitions() -> dict[str, tuple[str, str]]:
    """{message type: (its ros2msg definition, its RIHS01 hash)} of the graph's types."""
    return {t: tuple(d) for t, d in json.loads(DEFINITIONS.read_text()).items()}


def generated_definitions(types) -> dict[str, list[str]]:
    """What rosbags' Jazzy type store generates for each of ``types``: [definition, hash]."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    return {t: [store.generate_msgdef(t, ros_version=2)[0], store.hash_rihs01(t)]
            for t in sorted(types)}


def write_definitions() -> None:
    """:data:`DEFINITIONS` made again from rosbags, for every type of the topic table."""
    DEFINITIONS.write_text(json.dumps(generated_definitions({t.type for t in topics.TABLE}),
                                      indent=1) + "\n")


class BagError(InputError):
    """A path that is not a complete bag of this graph; the message says what is missing."""


def metadata(path: Path) -> dict:
    """The rosbag2_bagfile_information of a bag folder's metadata.yaml."""
    try:
        return read_yaml((Path(path) / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{path}/metadata.yaml is not rosbag2 metadata ({exc})") from None


def custom_data(path: Path) -> dict:
    """The bag's custom_data (rosbag2's {key: string}); {} when it has none."""
    custom = metadata(path).get("custom_data") or {}
    return custom if isinstance(custom, dict) else {}


def versions() -> dict[str, str]:
    """{package: installed version} of :data:`VERSIONED` in this environment ("" if absent;
    rclpy from its PyPI wheel ros-jazzy-rclpy or a ROS install's rclpy)."""
    out = {}
    for name in VERSIONED:
        found = ""
        for dist in ((name, "ros-jazzy-rclpy") if name == "rclpy" else (name,)):
            try:
                found = _dist.version(dist)
                break
            except _dist.PackageNotFoundError:
                continue
        out[name] = found
    return out


class BagWriter:
    """A rosbag2 bag folder as rosbag2's MCAP storage writes it (metadata.yaml version 9 and
    one ``<name>.mcap``, CDR messages, ``ros2msg`` schemas, each channel's offered QoS), with
    the mcap library's public :class:`mcap.writer.Writer`.

    :meth:`checkpoint` is that writer's ``flush()``: the pending chunk written out and the file
    flushed, so that a writer killed between checkpoints (SIGKILL, a lost machine) leaves a file
    that ``frictionga reindex`` reads up to the last one. Chunks are uncompressed (the
    recorder's time goes to the run, not to zstd) and close by themselves at
    :attr:`CHUNK_SIZE`. The methods follow rosbags' ``Writer`` (``set_custom_data``, ``open``,
    ``add_connection``, ``write``, ``close``); ``add_connection`` returns the channel id.
    """

    #: bytes of messages a chunk collects before it is written out (rosbags' and mcap's 1 MiB)
    CHUNK_SIZE = 1 << 20

    def __init__(self, path: Path):
        self.path = Path(path)
        self.file = self.path / f"{self.path.name}.mcap"
        self.custom: dict[str, str] = {}
        self.topics: list[dict] = []  # topic_metadata, as metadata.yaml lists them
        self.counts: dict[int, int] = {}  # channel id -> messages
        self.schemas: dict[str, int] = {}  # type -> schema id
        self.start = self.end = None
        self.mcap = None

    def set_custom_data(self, key: str, value: str) -> None:
        if not isinstance(value, str):
            raise TypeError(f"custom_data {key!r} must be a string, not {value!r}")
        self.custom[key] = value

    def open(self) -> None:
        """Create the folder (which must not exist) and start the MCAP file."""
        self.path.mkdir(mode=0o755, parents=True)
        self.stream = open(self.file, "xb")
        self.mcap = Writer(self.stream, chunk_size=self.CHUNK_SIZE,
                           compression=CompressionType.NONE)
        self.mcap.start(profile="ros2", library=f"frictionga_ros {versions()['frictionga_ros']}")

    def add_connection(self, topic: str, msgtype: str, *, typestore=None, msgdef=None,
                       rihs01: str = "", serialization_format: str = "cdr",
                       offered_qos_profiles=()) -> int:
        """A channel for ``topic``: its type's definition and RIHS01 hash given (``msgdef``),
        from ``typestore`` (rosbags' Jazzy store), or else the stored ones of the graph's
        types (:func:`definitions`); ``offered_qos_profiles`` rosbags
        :class:`~rosbags.interfaces.Qos` objects."""
        if msgdef is None and typestore is None:
            msgdef, rihs01 = definitions()[msgtype]
        elif msgdef is None:
            msgdef, _ = typestore.generate_msgdef(msgtype, ros_version=2)
            rihs01 = typestore.hash_rihs01(msgtype)
        if msgtype not in self.schemas:
            idl = msgdef.startswith("=" * 80 + "\nIDL: ")
            self.schemas[msgtype] = self.mcap.register_schema(
                msgtype, "ros2idl" if idl else "ros2msg", msgdef.encode())
        qos = dump_qos_v9(list(offered_qos_profiles))
        cid = self.mcap.register_channel(topic, serialization_format, self.schemas[msgtype], {
            "offered_qos_profiles": yaml.safe_dump(qos, sort_keys=False).strip(),
            "topic_type_hash": rihs01})
        self.topics.append({"name": topic, "type": msgtype,
                            "serialization_format": serialization_format,
                            "offered_qos_profiles": qos, "type_description_hash": rihs01})
        self.counts[cid] = 0
        return cid

    def write(self, channel: int, timestamp: int, data: bytes) -> None:
        """One message, logged and published at ``timestamp`` (ns)."""
        self.mcap.add_message(channel, log_time=timestamp, data=data, publish_time=timestamp)
        self.counts[channel] += 1
        self.start = timestamp if self.start is None else min(self.start, timestamp)
        self.end = timestamp if self.end is None else max(self.end, timestamp)

    def checkpoint(self) -> None:
        """Everything written so far onto the file (mcap's ``Writer.flush``)."""
        self.mcap.flush()

    def information(self) -> dict:
        """metadata.yaml's rosbag2_bagfile_information for what was written."""
        start, duration = self.start or 0, (self.end or 0) - (self.start or 0)
        count = sum(self.counts.values())

        def span():  # new dicts each time: no YAML anchors, which rosbag2's reader need not take
            return {"starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration}}
        return {"version": 9, "storage_identifier": "mcap",
                "relative_file_paths": [self.file.name], **span(), "message_count": count,
                "topics_with_message_count": [
                    {"topic_metadata": t, "message_count": n}
                    for t, n in zip(self.topics, self.counts.values())],
                "compression_format": "", "compression_mode": "",
                "files": [{"path": self.file.name, **span(), "message_count": count}],
                "custom_data": dict(self.custom) or None, "ros_distro": "jazzy"}

    def close(self) -> None:
        """Finish the MCAP (its summary, and the metadata as a ``rosbag2`` record, as rosbag2
        writes it), then metadata.yaml (written beside, then renamed into place)."""
        info = self.information()
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": yaml.safe_dump(
            info, sort_keys=False)})
        self.mcap.finish()
        self.stream.close()
        self.mcap = None
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
        tmp.replace(self.path / "metadata.yaml")
