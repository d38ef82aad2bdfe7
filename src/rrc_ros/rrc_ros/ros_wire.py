"""The 1 kHz messages on the wire without building a Python message: standard types
(sensor_msgs/JointState, rosgraph_msgs/Clock) serialized once by rclpy itself into a template,
then written and read in place at the offsets of their stamp and values.

Why: an rclpy publish of a JointState converts the Python message to C and serializes it
(~500 us here), a raw publish of bytes skips both (~60 us); a subscription that takes the bytes
(raw=True) skips the conversion back. The layout is never hand-written: the template is
rclpy's own serialization of a message with sentinel stamp and values, and the offsets are where
the sentinels landed. A message read here that is not of the template's layout (another
publisher's names, frame_id or field lengths) is decoded by rclpy as any message would be, so
nothing but speed depends on the layout.
"""

from __future__ import annotations

import contextlib
import math
import os
import struct
import sys

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from .messages import NS, MessageError, header_stamp_ns, joint_state, joint_vector, to_ns

__all__ = [
    "STAMP_AT",
    "JointStateWire",
    "PoseStampedWire",
    "ClockWire",
    "read_joint_vectors",
    "read_joint_vector",
    "raw_publish",
    "all_finite",
    "subscription_counter",
]

STAMP_AT = 4  # every std_msgs/Header and Clock: the stamp right after the 4-byte CDR header
# (messages.header_stamp_ns reads it)
_SEC, _NANOSEC = 1_234_567_891, 987_654_321  # sentinel stamp: a pattern no value makes


def _sentinels(j: int) -> np.ndarray:
    # values whose 8-byte patterns cannot occur in the template by accident, one set a field
    return np.array([math.pi * 1e-300 * (1 + i + 10 * j) for i in range(7)])


def _find_once(buffer: bytes, pattern: bytes, what: str) -> int:
    at = buffer.find(pattern)
    if at < 0 or buffer.find(pattern, at + 1) >= 0:
        raise RuntimeError(f"ros_wire: {what} not found exactly once in rclpy's serialization")
    return at


def _padding(template: bytes, msg_type, variable: set[int]) -> set[int]:
    """The bytes of `template` that rclpy's deserializer ignores (alignment padding), found by
    rclpy itself: a byte is padding when changing it leaves the decoded message the same."""
    reference = deserialize_message(template, msg_type)
    out = set()
    with _stderr_silenced():  # the typesupport prints each probe's expected decode error
        for i in range(STAMP_AT, len(template)):
            if i in variable:
                continue
            probe = bytearray(template)
            probe[i] ^= 0xFF
            try:
                same = deserialize_message(bytes(probe), msg_type) == reference
            except Exception:  # rclpy's own error types: the byte matters
                same = False
            if same:
                out.add(i)
    return out


@contextlib.contextmanager
def _stderr_silenced():
    """File descriptor 2 to /dev/null for the duration (C code writes there directly)."""
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def _runs(indices: list[int]) -> list[tuple[int, int]]:
    """Sorted indices as (first, last) of each run of consecutive ones."""
    runs: list[tuple[int, int]] = []
    for i in indices:
        if runs and runs[-1][1] == i - 1:
            runs[-1] = (runs[-1][0], i)
        else:
            runs.append((i, i))
    return runs


class _Template:
    """A message of a fixed layout in place: rclpy's serialization of `msg` (type `msg_type`)
    whose stamp is the sentinel and whose `blocks` (name -> the sentinel float64 values it holds)
    are where the values go. Offsets, padding and the bytes every message of this layout shares
    are found from it (module docstring)."""

    def __init__(self, msg, msg_type, blocks: dict[str, np.ndarray], what: str):
        self.what = what
        self.buffer = bytearray(serialize_message(msg))
        template = bytes(self.buffer)
        padded_size = len(template)
        stamp = np.array([_SEC, _NANOSEC], dtype="<u4").tobytes()
        if _find_once(template, stamp, "the stamp") != STAMP_AT:
            raise RuntimeError(f"ros_wire: the {what} stamp is not at the header's start")
        self.offsets = {
            b: _find_once(template, v.astype("<f8").tobytes(), f"the {b} values")
            for b, v in blocks.items()
        }
        self.counts = {b: len(v) for b, v in blocks.items()}
        # what a message of this layout has in common with the template: every byte but the
        # stamp, the values and the alignment padding (which the serializer leaves unwritten:
        # it differs from process to process, so it is zeroed here and never compared)
        variable = set(range(STAMP_AT, STAMP_AT + 8))
        for b, o in self.offsets.items():
            variable.update(range(o, o + 8 * self.counts[b]))
        padding = _padding(template, msg_type, variable)
        compared = [i for i in range(len(template)) if i not in variable and i not in padding]
        # rmw_serialize leaves trailing padding that a publisher's own serialization does not
        # send: the message ends with its last byte that matters
        end = max(compared[-1], *(o + 8 * self.counts[b] - 1 for b, o in self.offsets.items()))
        end += 1
        for i in padding:
            self.buffer[i] = 0
        del self.buffer[end:]
        template = bytes(self.buffer)
        self._fixed = [(a, b + 1, template[a : b + 1]) for a, b in _runs(compared)]
        self._compared = np.array(compared, dtype=np.intp)  # read_many's columns to compare
        self._compared_bytes = np.frombuffer(template, dtype=np.uint8)[self._compared]
        self.size, self._padded_size = end, padded_size
        if any((o - STAMP_AT) % 8 for o in self.offsets.values()):
            raise RuntimeError(f"ros_wire: {what} doubles not 8-aligned in the payload")
        self._stamp = np.frombuffer(self.buffer, dtype="<u4", count=2, offset=STAMP_AT)
        self._views = tuple(
            np.frombuffer(self.buffer, dtype="<f8", count=self.counts[b], offset=o)
            for b, o in self.offsets.items()
        )
        self._readers = {
            b: (struct.Struct(f"<{self.counts[b]}d"), o) for b, o in self.offsets.items()
        }

    def write(self, ns: int, *arrays) -> bytes:
        """The message stamped ns (sim time) with `arrays` (one a block, in order)."""
        self._stamp[0], self._stamp[1] = ns // NS, ns % NS
        for view, values in zip(self._views, arrays):
            view[:] = values
        return bytes(self.buffer)

    def read(self, raw: bytes) -> tuple[int, dict[str, tuple[float, ...]]] | None:
        """(stamp ns, {block: its values}), or None for a message of another layout."""
        if not self.size <= len(raw) <= self._padded_size or any(
            raw[a:b] != part for a, b, part in self._fixed
        ):
            return None
        return header_stamp_ns(raw), {
            b: reader.unpack_from(raw, o) for b, (reader, o) in self._readers.items()
        }

    def read_many(self, raws: list[bytes]) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """`read` of many messages at once, with numpy over the messages of each length (a bag's
        tens of thousands): (read (n,) bool: the message has this layout, stamps ns (n,) int64,
        {block: (n, count) float64}), a row as read() gives it where read (zeros elsewhere: a
        message of another layout is for the caller's generic decoder)."""
        n = len(raws)
        lengths = np.fromiter(map(len, raws), dtype=np.int64, count=n)
        ok = np.zeros(n, dtype=bool)
        stamps = np.zeros(n, dtype=np.int64)
        values = {b: np.zeros((n, c)) for b, c in self.counts.items()}
        for size in np.unique(lengths[(lengths >= self.size) & (lengths <= self._padded_size)]):
            at = np.flatnonzero(lengths == size)
            rows = np.frombuffer(b"".join([raws[i] for i in at]), dtype=np.uint8)
            rows = rows.reshape(len(at), int(size))
            same = (rows[:, self._compared] == self._compared_bytes).all(axis=1)
            at, rows = at[same], rows[same]
            ok[at] = True  # the encapsulation bytes are compared: little-endian, as the template
            sec = np.ascontiguousarray(rows[:, STAMP_AT : STAMP_AT + 4]).view("<i4")[:, 0]
            nanosec = np.ascontiguousarray(rows[:, STAMP_AT + 4 : STAMP_AT + 8]).view("<u4")
            stamps[at] = sec.astype(np.int64) * NS + nanosec[:, 0].astype(np.int64)
            for b, o in self.offsets.items():
                block = rows[:, o : o + 8 * self.counts[b]]
                values[b][at] = np.ascontiguousarray(block).view("<f8")
        return ok, stamps, values


class JointStateWire(_Template):
    """A sensor_msgs/JointState of joint_1..joint_7, empty frame_id, and 7 values in each of
    `fields` (position, velocity, effort; the others empty): `write(ns, *arrays)` returns its
    bytes, ready for a raw publish; `read(raw)` returns (stamp ns, {field: (7,) array}) for a
    message of this layout, None for any other."""

    def __init__(self, fields: tuple[str, ...]):
        self.fields = tuple(fields)
        values = {f: _sentinels(j) for j, f in enumerate(self.fields)}
        msg = joint_state(0.0, **values)
        msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC, _NANOSEC
        super().__init__(msg, JointState, values, "JointState")

    def check(self) -> None:
        """What write() makes is what rclpy reads: stamp, names and values (raises otherwise)."""
        arrays = [np.arange(7.0) + 0.25 + 10 * i for i in range(len(self.fields))]
        raw = self.write(12 * NS + 345, *arrays)
        msg = deserialize_message(raw, JointState)
        got = [list(getattr(msg, f)) for f in self.fields]
        if (msg.header.stamp.sec, msg.header.stamp.nanosec) != (12, 345) or got != [
            a.tolist() for a in arrays
        ]:
            raise RuntimeError(f"ros_wire: JointState layout is not rclpy's ({msg})")
        parsed = self.read(serialize_message(msg))
        if parsed is None or parsed[0] != 12 * NS + 345:
            raise RuntimeError("ros_wire: rclpy's JointState is not read back")


class PoseStampedWire(_Template):
    """A geometry_msgs/PoseStamped in frame `frame_id`: `write(ns, pose7)` with pose7 = position
    x, y, z (m) then orientation x, y, z, w; `read(raw)` returns (stamp ns, {"pose": 7 values})
    for a message of this layout (this frame_id), None for any other."""

    def __init__(self, frame_id: str):
        self.frame_id = frame_id
        pose7 = _sentinels(0)
        msg = PoseStamped()
        msg.header.stamp.sec, msg.header.stamp.nanosec = _SEC, _NANOSEC
        msg.header.frame_id = frame_id
        p, o = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(v) for v in pose7)
        super().__init__(msg, PoseStamped, {"pose": pose7}, "PoseStamped")
        self.check()

    def check(self) -> None:
        """What write() makes is what rclpy reads (raises otherwise)."""
        pose7 = np.arange(7.0) + 0.5
        msg = deserialize_message(self.write(12 * NS + 345, pose7), PoseStamped)
        p, o = msg.pose.position, msg.pose.orientation
        if (
            (msg.header.stamp.sec, msg.header.stamp.nanosec) != (12, 345)
            or msg.header.frame_id != self.frame_id
            or [p.x, p.y, p.z, o.x, o.y, o.z, o.w] != pose7.tolist()
        ):
            raise RuntimeError(f"ros_wire: PoseStamped layout is not rclpy's ({msg})")


class ClockWire:
    """A rosgraph_msgs/Clock: `write(ns)` returns its bytes (checked against rclpy's at start)."""

    def __init__(self):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = _SEC, _NANOSEC
        self.buffer = bytearray(serialize_message(msg))
        if header_stamp_ns(bytes(self.buffer)) != _SEC * NS + _NANOSEC:
            raise RuntimeError("ros_wire: the Clock stamp is not at the message's start")
        self._stamp = np.frombuffer(self.buffer, dtype="<u4", count=2, offset=STAMP_AT)

    def write(self, ns: int) -> bytes:
        self._stamp[0], self._stamp[1] = ns // NS, ns % NS
        return bytes(self.buffer)


def all_finite(values) -> bool:
    """Whether every value (a sequence of floats) is finite, at the cost of one Python sum: a sum
    is finite only if every value is (one that overflows says False: the caller's slower path
    then looks value by value)."""
    return math.isfinite(sum(values))


def read_joint_vectors(
    raw: bytes, wire: JointStateWire, fields: tuple[str, ...]
) -> tuple[int, list[np.ndarray] | None, str | None]:
    """(stamp ns, the `fields` of a serialized JointState as (7,) arrays, None) or (stamp, None,
    what is wrong with it): at the wire's offsets when the message has its layout and finite
    values, else decoded and validated by rclpy and messages.joint_vector (the same refusals)."""
    parsed = wire.read(raw) if all(f in wire.offsets for f in fields) else None
    if parsed is not None:
        values = [parsed[1][f] for f in fields]
        if all(all_finite(v) for v in values):
            return parsed[0], [np.array(v) for v in values], None
    try:
        msg = deserialize_message(raw, JointState)
    except Exception as exc:  # rclpy raises its own error types for bytes it cannot decode
        stamp = header_stamp_ns(raw) if len(raw) >= 12 else -1
        return stamp, None, f"undecodable JointState: {exc}"
    stamp = to_ns(msg.header.stamp)
    try:
        return stamp, [joint_vector(msg, f) for f in fields], None
    except MessageError as exc:
        return stamp, None, str(exc)


def read_joint_vector(
    raw: bytes, wire: JointStateWire, field: str
) -> tuple[int, np.ndarray | None, str | None]:
    """read_joint_vectors of one field: (stamp ns, (7,) array or None, None or the refusal)."""
    stamp, values, error = read_joint_vectors(raw, wire, (field,))
    return stamp, None if values is None else values[0], error


def raw_publish(publisher):
    """A function that publishes serialized bytes on `publisher` (an rclpy Publisher): what
    Publisher.publish does for bytes (the handle held while in use, then publish_raw), without its
    two isinstance checks against the message class, which cost a 1 kHz publisher here as much as
    the publish itself (py-spy, 2026-12-16)."""
    handle = publisher.handle

    def publish(raw: bytes) -> None:
        with handle:
            handle.publish_raw(raw)

    return publish


def subscription_counter(publisher):
    """`publisher.get_subscription_count` without rclpy's wrapper around it (the handle held for
    the call): 0.5 us instead of 2.2 us here, for a node that asks every tick. Only for a node that
    never destroys the publisher while another thread may ask (ours are single-threaded)."""
    return publisher.handle.get_subscription_count
