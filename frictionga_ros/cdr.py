"""The CDR (little-endian, XCDR1: what rclpy and rosbag2 put on the wire and in bags) of the
graph's per-sample messages, with struct instead of a message library. The nodes publish and
take their lock-step streams as these bytes (rclpy publishes bytes as they are and hands a raw
subscription the bytes), so no Python message object is built or converted per sample: that
conversion was most of a node's time (benchmarks.skeleton: the graph's messages as objects
about 1,100 samples/s, as bytes about 3,200).

One coder per message type: JointState, WrenchStamped and Vector3Stamped each a class that
encodes a fixed layout in one pack and decodes it in one unpack, reading any other layout
field by field with every bound checked (the graph's instances: :data:`JOINT_STATE`,
:data:`WRENCH`, :data:`VECTOR3`); TFMessage (the recorder's and the plant's /tf), Clock and
std_msgs/String (parameter sets, counts; for `frictionga reindex`) each a function.
Measured here: a rosbags serialization of a two-transform TFMessage 41 us, an rclpy
deserialization of a JointState 34 us; these take a few microseconds. Tests compare every
function with rclpy's and rosbags' own, byte for byte (test/test_cdr.py).

Offsets are counted from the end of the 4-byte encapsulation header; primitives are aligned
to their size.
"""
from __future__ import annotations

import struct

from .core import description

HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation, options 0
_U32 = struct.Struct("<I")


class CdrError(ValueError):
    """Bytes that are not the expected message."""


class _Writer:
    def __init__(self):
        self.b = bytearray()

    def pad(self, n: int) -> None:
        self.b += b"\x00" * ((-len(self.b)) % n)

    def u32(self, v: int) -> None:
        self.pad(4)
        self.b += _U32.pack(v)

    def stamp(self, ns: int) -> None:
        self.pad(4)
        self.b += struct.pack("<iI", ns // 1_000_000_000, ns % 1_000_000_000)

    def string(self, s: str) -> None:
        raw = s.encode() + b"\x00"
        self.u32(len(raw))
        self.b += raw

    def f64s(self, values) -> None:
        self.pad(8)
        self.b += struct.pack(f"<{len(values)}d", *values)

    def bytes(self) -> bytes:
        return HEADER + bytes(self.b)


def tf_message(ns: int, transforms) -> bytes:
    """A tf2_msgs/TFMessage, every transform stamped ``ns``, from (parent, child, xyz, xyzw)."""
    w = _Writer()
    w.u32(len(transforms))
    for parent, child, xyz, q in transforms:
        w.stamp(ns)
        w.string(parent)
        w.string(child)
        w.f64s(tuple(xyz) + tuple(q))
    return w.bytes()


def stamp_ns(data: bytes) -> int:
    """The stamp in ns of a message that begins with one (a header's, or /clock's time), in
    either byte order; struct.error when the bytes are too short."""
    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


def string_data(data: bytes) -> str:
    """The ``data`` of a std_msgs/String (UTF-8, without its terminating NUL)."""
    if len(data) < 9 or data[:2] != b"\x00\x01":
        raise CdrError("not little-endian CDR")
    try:
        (n,) = _U32.unpack_from(data, 4)
    except struct.error:
        raise CdrError("too short for a String") from None
    if n < 1 or 8 + n > len(data) or data[8 + n - 1] != 0:
        raise CdrError("not a String (length or terminator)")
    try:
        return bytes(data[8:8 + n - 1]).decode()
    except UnicodeDecodeError:
        raise CdrError("a String that is not UTF-8") from None


# -- the lock-step streams: fixed layouts packed in one call, read with every bound checked --

def _prefix(frame_id: str, names=None) -> bytes:
    """The bytes after a header's stamp: frame_id, and for a JointState its names."""
    w = _Writer()
    w.stamp(0)
    w.string(frame_id)
    if names is not None:
        w.u32(len(names))
        for n in names:
            w.string(n)
    return bytes(w.b[8:])


class JointStateCoder:
    """sensor_msgs/JointState with a fixed frame_id and joint names, stamped per message."""

    def __init__(self, names, frame_id: str = ""):
        self.names, self.frame_id = list(names), frame_id
        self.prefix = _prefix(frame_id, self.names)
        self._structs: dict[tuple[int, int, int], struct.Struct] = {}
        self._fast: dict[int, tuple[struct.Struct, tuple[int, int, int]]] = {}

    def _struct(self, lens: tuple[int, int, int]) -> struct.Struct:
        fmt, off = f"<iI{len(self.prefix)}s", 8 + len(self.prefix)
        for n in lens:
            pad = (-off) % 4
            fmt, off = fmt + f"{pad}xI", off + pad + 4
            if n:  # an empty sequence is its length alone (as Fast CDR writes it)
                pad = (-off) % 8
                fmt, off = fmt + f"{pad}x{n}d", off + pad + 8 * n
        return struct.Struct(fmt)

    def expect(self, *lens: tuple[int, int, int]) -> "JointStateCoder":
        """Read messages of these array lengths fast (decode); returns self."""
        for n in lens:
            st = self._structs.get(n) or self._structs.setdefault(n, self._struct(n))
            self._fast[4 + st.size] = (st, n)
        return self

    def decode(self, data) -> tuple:
        """(sec, nanosec, frame_id, names, position, velocity, effort): one unpack when the message has this coder's frame_id,
        names and an expected layout, else read field by field with every bound checked
        (CdrError names what is wrong)."""
        fast = self._fast.get(len(data))
        if fast is not None and bytes(data[:4]) == HEADER and \
                data[12:12 + len(self.prefix)] == self.prefix:
            st, (n1, n2, n3) = fast
            v = st.unpack_from(data, 4)
            lens, i = (v[3], v[4 + n1], v[5 + n1 + n2]), 4
            if lens == (n1, n2, n3):
                p, i = v[i:i + n1], i + n1 + 1
                q, i = v[i:i + n2], i + n2 + 1
                return v[0], v[1], self.frame_id, self.names, p, q, v[i:i + n3]
        return _read_joint_state(data)

    def encode(self, ns: int, position, velocity, effort) -> bytes:
        lens = (len(position), len(velocity), len(effort))
        st = self._structs.get(lens)
        if st is None:
            st = self._structs[lens] = self._struct(lens)
        return HEADER + st.pack(ns // 1_000_000_000, ns % 1_000_000_000, self.prefix,
                                lens[0], *position, lens[1], *velocity, lens[2], *effort)


class WrenchStampedCoder:
    """geometry_msgs/WrenchStamped with a fixed frame_id (force, torque: 3 floats each)."""

    def __init__(self, frame_id: str):
        prefix = _prefix(frame_id)
        pad = (-(8 + len(prefix))) % 8
        self._st = struct.Struct(f"<iI{len(prefix)}s{pad}x6d")
        self.prefix, self.frame_id = prefix, frame_id

    def encode(self, ns: int, force, torque=(0.0, 0.0, 0.0)) -> bytes:
        return HEADER + self._st.pack(ns // 1_000_000_000, ns % 1_000_000_000, self.prefix,
                                      *force, *torque)

    def decode(self, data) -> tuple:
        """(sec, nanosec, frame_id, force (x, y, z), torque (x, y, z)): one unpack when the
        frame_id is this coder's, else read field by field (CdrError)."""
        if len(data) == 4 + self._st.size and bytes(data[:4]) == HEADER and \
                data[12:12 + len(self.prefix)] == self.prefix:
            v = self._st.unpack_from(data, 4)
            return v[0], v[1], self.frame_id, v[3:6], v[6:9]
        return _read_wrench_stamped(data)


class Vector3StampedCoder(WrenchStampedCoder):
    """geometry_msgs/Vector3Stamped with a fixed frame_id."""

    def __init__(self, frame_id: str = ""):
        prefix = _prefix(frame_id)
        pad = (-(8 + len(prefix))) % 8
        self._st = struct.Struct(f"<iI{len(prefix)}s{pad}x3d")
        self.prefix, self.frame_id = prefix, frame_id

    def decode(self, data) -> tuple:
        """(sec, nanosec, frame_id, vector (x, y, z), ()): one unpack when the frame_id is
        this coder's, else read field by field (CdrError)."""
        if len(data) == 4 + self._st.size and bytes(data[:4]) == HEADER and \
                data[12:12 + len(self.prefix)] == self.prefix:
            v = self._st.unpack_from(data, 4)
            return v[0], v[1], self.frame_id, v[3:6], ()
        r = _Reader(data, "Vector3Stamped")
        sec, nsec = r.stamp()
        return sec, nsec, r.string(), r.f64s(3), ()

    def encode(self, ns: int, vector) -> bytes:  # type: ignore[override]
        return HEADER + self._st.pack(ns // 1_000_000_000, ns % 1_000_000_000, self.prefix,
                                      *vector)


_STAMP = struct.Struct("<iI")


def clock(ns: int) -> bytes:
    """A rosgraph_msgs/Clock."""
    return HEADER + _STAMP.pack(ns // 1_000_000_000, ns % 1_000_000_000)


class _Reader:
    """Sequential reads of a CDR body, every one bounds-checked (CdrError beyond the end)."""

    def __init__(self, data, what: str):
        if len(data) < 12 or bytes(data[:2]) != b"\x00\x01":
            raise CdrError(f"not a little-endian CDR {what}")
        self.data, self.off, self.what = data, 0, what

    def _need(self, n: int) -> int:
        start = 4 + self.off
        if start + n > len(self.data):
            raise CdrError(f"truncated {self.what}")
        self.off += n
        return start

    def align(self, n: int) -> None:
        self.off += (-self.off) % n

    def stamp(self) -> tuple[int, int]:
        self.align(4)
        return _STAMP.unpack_from(self.data, self._need(8))

    def u32(self) -> int:
        self.align(4)
        return _U32.unpack_from(self.data, self._need(4))[0]

    def string(self) -> str:
        n = self.u32()
        if n < 1:
            raise CdrError(f"a string without its terminator in a {self.what}")
        start = self._need(n)
        raw = bytes(self.data[start:start + n])
        if raw[-1] != 0:
            raise CdrError(f"a string without its terminator in a {self.what}")
        try:
            return raw[:-1].decode()
        except UnicodeDecodeError:
            raise CdrError(f"a string that is not UTF-8 in a {self.what}") from None

    def f64s(self, n: int) -> tuple[float, ...]:
        if n == 0:  # an empty sequence is its length alone
            return ()
        self.align(8)
        return struct.unpack_from(f"<{n}d", self.data, self._need(8 * n))

    def f64_sequence(self, limit: int = 64) -> tuple[float, ...]:
        n = self.u32()
        if n > limit:
            raise CdrError(f"a sequence of {n} values in a {self.what} (at most {limit} read)")
        return self.f64s(n)


def _read_joint_state(data) -> tuple:
    """(sec, nanosec, frame_id, names, position, velocity, effort) of a sensor_msgs/JointState."""
    r = _Reader(data, "JointState")
    sec, nsec = r.stamp()
    frame = r.string()
    n = r.u32()
    if n > 64:
        raise CdrError(f"a JointState naming {n} joints (at most 64 read)")
    names = [r.string() for _ in range(n)]
    return sec, nsec, frame, names, r.f64_sequence(), r.f64_sequence(), r.f64_sequence()


def _read_wrench_stamped(data) -> tuple:
    """(sec, nanosec, frame_id, force (x, y, z), torque (x, y, z)) of a WrenchStamped."""
    r = _Reader(data, "WrenchStamped")
    sec, nsec = r.stamp()
    frame = r.string()
    return sec, nsec, frame, r.f64s(3), r.f64s(3)


def float64_multi_array(data) -> tuple[float, ...]:
    """The data of a std_msgs/Float64MultiArray (its layout read and passed over)."""
    r = _Reader(data, "Float64MultiArray")
    n = r.u32()
    if n > 64:
        raise CdrError(f"a Float64MultiArray of {n} dimensions (at most 64 read)")
    for _ in range(n):
        r.string(), r.u32(), r.u32()
    r.u32()
    return r.f64_sequence(limit=1 << 16)


def check(type_name: str, data) -> None:
    """Decode ``data`` whole as the ROS type ``type_name`` of a per-sample stream (JointState,
    WrenchStamped, Vector3Stamped, Clock, Float64MultiArray); CdrError names what is wrong.
    The recorder writes only messages this accepts."""
    r = _Reader(data, type_name.rsplit("/", 1)[-1])
    if type_name == "sensor_msgs/msg/JointState":
        _read_joint_state(data)
    elif type_name == "geometry_msgs/msg/WrenchStamped":
        _read_wrench_stamped(data)
    elif type_name == "geometry_msgs/msg/Vector3Stamped":
        r.stamp(), r.string(), r.f64s(3)
    elif type_name == "rosgraph_msgs/msg/Clock":
        r.stamp()
    elif type_name == "std_msgs/msg/Float64MultiArray":
        float64_multi_array(data)
    else:
        raise CdrError(f"no decoder for {type_name}")


# -- the graph's coders: one per lock-step message type, its joints and surface frame --------

#: /joint_states, /ground_truth/joint_states (2, 2, 2 values) and /joint_command (0, 0, 2)
JOINT_STATE = JointStateCoder(description.JOINTS).expect((2, 2, 2), (0, 0, 2))
#: /contact_wrench, /ground_truth/contact_wrench, /compensation, /u in the surface frame
WRENCH = WrenchStampedCoder(description.SURFACE)
#: /learner/candidate and the recorder's task-space topics (no frame)
VECTOR3 = Vector3StampedCoder("")
