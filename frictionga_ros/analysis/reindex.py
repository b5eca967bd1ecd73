"""``frictionga reindex BAG``: make a bag whose recorder did not close it readable again (as
``ros2 bag reindex`` does for rosbag2), marked incomplete.

A recorder killed by SIGKILL, a lost machine or a full disk leaves a .mcap without its summary
and footer (rosbags and the mcap reader's indexed mode refuse it) and no metadata.yaml. The
recorder checkpoints its bag every half second (recorder.CHECKPOINT: the mcap writer's flush),
so the file holds everything up to the last checkpoint. Reindexing reads the file record by
record (the mcap stream reader) up to the first damaged record, writes every message it holds
into a new, closed MCAP with the same topics, types and offered QoS (the recorder's writer,
bagfile.BagWriter, which also writes metadata.yaml), and keeps the original beside it as
``<name>.mcap.unindexed``. custom_data:
frictionga.complete "false", frictionga.reindexed "true", the run's parameters rebuilt from the
nodes' /frictionga/parameters messages in the bag (frictionga.params, parameters_from), the
topics and namespace as the recorder names them.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from .. import topics
from ..bagfile import BagError, BagWriter
from ..cdr import string_data
from ..core import params


def _messages(path: Path):
    """(schemas, channels, message iterator, error) of an MCAP read as a stream."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    state = {"error": None}

    def gen():
        with open(path, "rb") as f:
            try:
                for record in StreamReader(f, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        yield record
            except (McapError, EOFError, ValueError, OSError) as exc:
                state["error"] = f"{type(exc).__name__}: {exc}"
            except Exception as exc:  # noqa: BLE001 - a damaged record, whatever it raises
                state["error"] = f"{type(exc).__name__}: {exc}"
    return schemas, channels, gen(), state


def reindex(bag: str | Path, force: bool = False) -> dict:
    """Rebuild ``bag``; a dict of what was found. BagError when it is not a bag folder, has
    no .mcap, is closed already (unless ``force``), or cannot be written (a full disk: the
    partial rebuild is removed, the bag left as it was)."""
    bag = Path(bag)
    tmp = bag.parent / f".{bag.name}.reindex"
    try:
        return _reindex(bag, tmp, force)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise BagError(f"cannot reindex {bag}: {exc.strerror or exc} "
                       f"({type(exc).__name__}{f', errno {exc.errno}' if exc.errno else ''}) "
                       f"while writing the rebuilt bag beside it; nothing was changed in {bag}"
                       ) from None


def _reindex(bag: Path, tmp: Path, force: bool) -> dict:
    """Rebuild the bag in ``tmp`` (every whole message of its one .mcap file), then put the
    new file and metadata.yaml in place, the old file kept beside them."""
    if not bag.is_dir():
        raise BagError(f"{bag} is not a bag folder")
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{bag} holds {len(files)} .mcap files; reindex takes a bag of one")
    (src,) = files
    if (bag / "metadata.yaml").is_file() and not force:
        raise BagError(f"{bag} has its metadata.yaml already (the recorder closed it); "
                       f"--force rebuilds it anyway")
    if tmp.exists():
        shutil.rmtree(tmp)
    schemas, channels, stream, state = _messages(src)
    writer = BagWriter(tmp)
    writer.open()
    try:
        counts, names, node_params = _copy(writer, schemas, channels, stream)
        _mark_reindexed(writer, names, node_params)
    finally:
        writer.close()
    kept = _swap_in(bag, tmp, src, force)
    return {"messages": sum(counts.values()), "topics": counts, "damaged": state["error"],
            "kept": kept.name, "parameters_from": sorted(node_params)}


def _copy(writer, schemas: dict, channels: dict, stream) -> tuple[dict, dict, dict]:
    """Every message of ``stream`` into ``writer``, then every channel the file declares that
    no message reached (the recorder opens them all at once: an early cut leaves some empty);
    the counts per topic (0 for those), the topic-table rows' names in the bag, and each
    node's parameter set."""
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    conns, counts, names = {}, {}, {}
    node_params: dict[str, dict] = {}
    for m in stream:
        ch = channels.get(m.channel_id)
        if ch is None:
            continue
        if m.channel_id not in conns:
            conns[m.channel_id] = _connection(writer, store, schemas, ch, names)
        writer.write(conns[m.channel_id], m.log_time, m.data)
        counts[ch.topic] = counts.get(ch.topic, 0) + 1
        if ch.topic == names.get(topics.PARAMETERS.name):
            _parameters(m.data, node_params)
    for cid, ch in channels.items():
        if cid not in conns and ch.schema_id in schemas:
            conns[cid] = _connection(writer, store, schemas, ch, names)
            counts.setdefault(ch.topic, 0)
    return counts, names, node_params


def _connection(writer, store, schemas: dict, ch, names: dict) -> int:
    """The rebuilt bag's connection for channel ``ch`` (the Jazzy definition where rosbags
    knows the type, else the schema the file carries); its topic-table row into ``names``."""
    from rosbags.rosbag2.metadata import parse_qos
    schema = schemas.get(ch.schema_id)
    msgtype = schema.name if schema else ""
    qos = parse_qos(ch.metadata.get("offered_qos_profiles", "[]")) \
        if ch.metadata.get("offered_qos_profiles") else []
    if msgtype in store.types:
        cid = writer.add_connection(ch.topic, msgtype, typestore=store,
                                    serialization_format="cdr", offered_qos_profiles=qos)
    else:
        cid = writer.add_connection(ch.topic, msgtype, msgdef=schema.data.decode(), rihs01="",
                                    serialization_format="cdr", offered_qos_profiles=qos)
    rows = [t for t in topics.TABLE if ch.topic == t.default or
            ch.topic.endswith("/" + t.name.lstrip("/"))]
    if rows:  # the longest: /a/ground_truth/joint_states is not joint_states
        names[max(rows, key=lambda t: len(t.name)).name] = ch.topic
    return cid


def _mark_reindexed(writer, names: dict, node_params: dict) -> None:
    """The rebuilt bag's custom_data: incomplete and reindexed, its topic names, namespace
    and parameter senders, and the run's parameters where the nodes' sets give them."""
    namespace = _namespace(node_params)
    writer.set_custom_data("frictionga.complete", "false")
    writer.set_custom_data("frictionga.reindexed", "true")
    writer.set_custom_data("frictionga.topics", json.dumps(names))
    writer.set_custom_data("frictionga.namespace", namespace)
    writer.set_custom_data("frictionga.parameters_from", ",".join(sorted(node_params)))
    recorder = node_params.get(namespace.rstrip("/") + "/recorder", {})
    try:
        run = params.run_from_nodes(node_params, {**params.validate({}).as_dict(), **{
            k: v for k, v in recorder.items() if k in params.SPECS}}, namespace)
        writer.set_custom_data("frictionga.params", json.dumps(run))
        writer.set_custom_data("frictionga.samples", str(params.validate(run).samples))
    except params.ParameterError:
        pass  # the report says the parameters are missing


def _swap_in(bag: Path, tmp: Path, src: Path, force: bool) -> Path:
    """The new bag's file in place of the old, the old kept beside it (returned): everything
    that needs space is written before the bag is touched, then only renames."""
    (new_mcap,) = tmp.glob("*.mcap")
    meta = (tmp / "metadata.yaml").read_text().replace(new_mcap.name, src.name)
    (tmp / "metadata.final").write_text(meta)
    kept = src.with_name(src.name + ".unindexed")
    if kept.exists() and force:
        kept.unlink()
    src.rename(kept)
    new_mcap.rename(src)
    os.replace(tmp / "metadata.final", bag / "metadata.yaml")
    shutil.rmtree(tmp)
    return kept


def _parameters(data: bytes, out: dict) -> None:
    """A /frictionga/parameters message (CDR of std_msgs/String with the node's JSON); one
    that does not parse is left out (the report then says what is missing)."""
    try:
        m = json.loads(string_data(data))
        out[str(m["node"])] = dict(m["params"])
    except (ValueError, KeyError, TypeError):  # CdrError is a ValueError
        pass


def _namespace(node_params: dict) -> str:
    """The graph's namespace: the recorder's (whose messages these are), else the plant's."""
    for node in ("/recorder", "/plant"):
        for name in sorted(node_params):
            if name.endswith(node):
                return name[: -len(node)] or "/"
    return "/"
