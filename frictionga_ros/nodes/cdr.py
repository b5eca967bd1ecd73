"""The few CDR (little-endian, XCDR1 as rosbag2 stores it) encodings and decodings the recorder
does per sample, with struct instead of a message library: reading the joint positions of a
JointState and the force of a WrenchStamped, writing a TFMessage and a Vector3Stamped, and
(for `frictionga reindex`) reading a std_msgs/String.
Measured here: a rosbags serialization of a two-transform TFMessage 41 us, an rclpy
deserialization of a JointState 34 us; these take a few microseconds. Tests compare every
function with rclpy's and rosbags' own (test/test_cdr.py).

Offsets are counted from the end of the 4-byte encapsulation header; primitives are aligned
to their size.
"""
from __future__ import annotations

import struct

HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation, options 0
_U32, _F64 = struct.Struct("<I"), struct.Struct("<d")


class CdrError(ValueError):
    """Bytes that are not the expected message."""


def _string_end(data: bytes, off: int) -> int:
    """Offset just after the string starting at ``off`` (body offsets)."""
    off += (-off) % 4
    (n,) = _U32.unpack_from(data, 4 + off)
    return off + 4 + n


def _check_header(data: bytes) -> None:
    if len(data) < 12 or data[:2] != b"\x00\x01":
        raise CdrError("not little-endian CDR")


def joint_positions(data: bytes) -> tuple[float, ...]:
    """The ``position`` array of a sensor_msgs/JointState."""
    _check_header(data)
    try:
        off = _string_end(data, 8)  # header: stamp (8 bytes), frame_id
        off += (-off) % 4
        (names,) = _U32.unpack_from(data, 4 + off)
        off += 4
        for _ in range(names):
            off = _string_end(data, off)
        off += (-off) % 4
        (n,) = _U32.unpack_from(data, 4 + off)
        off += 4
        off += (-off) % 8
        return struct.unpack_from(f"<{n}d", data, 4 + off)
    except struct.error as exc:
        raise CdrError(f"truncated JointState ({exc})") from None


def wrench_force(data: bytes) -> tuple[float, float, float]:
    """``wrench.force`` (x, y, z) of a geometry_msgs/WrenchStamped."""
    _check_header(data)
    try:
        off = _string_end(data, 8)
        off += (-off) % 8
        return struct.unpack_from("<3d", data, 4 + off)
    except struct.error as exc:
        raise CdrError(f"truncated WrenchStamped ({exc})") from None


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


def vector3_stamped(ns: int, vec, frame_id: str = "") -> bytes:
    """A geometry_msgs/Vector3Stamped stamped ``ns``."""
    w = _Writer()
    w.stamp(ns)
    w.string(frame_id)
    w.f64s(tuple(float(v) for v in vec))
    return w.bytes()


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
