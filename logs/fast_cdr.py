"""CDR encoders for the three per-tick channels (/joint_states, /tf, /soma/tree/tick), byte-identical to
mcap-ros2-support's.

Kept on purpose instead of a library encoder (reviewed, session 2): measured on the make-run cube assembly,
mcap-ros2-support's interpreting encoder costs 25 us per JointState and 150 us per 9-frame TFMessage (~2 % of
that run's wall time), and rosbags' public `serialize_cdr` costs ~0.55 s per run to parse and generate code
for the run's types (~5 %), either of which alone uses the whole <= 5 % logging budget.

The Tick takes ~10 us with the library and 0.4 us here (each microsecond per tick is ~0.03 % of that run).
A layout (the joint names, the frame names) is fixed for a whole run, so its constant bytes (lengths, names,
padding) are worked out once and cached; each message is then one `struct.pack` of the stamp and the numbers.
Tests compare every byte with the library's encoder. Every other type goes through the library.
"""

from __future__ import annotations

import functools
import struct
from collections.abc import Sequence

# CDR little-endian encapsulation header; alignment counts from the byte after it.
_HEADER = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")


class _Layout:
    """Builds a struct format while tracking the CDR offset, so every padding byte is known in advance: runs of
    constant bytes become one `s` field (a blob), the numbers of each message become number fields."""

    def __init__(self) -> None:
        self.fmt = ["<"]
        self.blobs: list[bytes] = []
        self._pending: list[bytes] = [_HEADER]
        self.offset = 0  # bytes after the encapsulation header, which is what CDR aligns to

    def const(self, data: bytes) -> None:
        self._pending.append(data)
        self.offset += len(data)

    def align(self, size: int) -> None:
        self.const(b"\0" * (-self.offset % size))

    def u32(self, value: int) -> None:
        self.align(4)
        self.const(_U32.pack(value))

    def string(self, text: str) -> None:
        raw = text.encode("utf-8")
        self.u32(len(raw) + 1)
        self.const(raw + b"\0")

    def numbers(self, code: str, size: int, count: int = 1) -> None:
        """`count` numbers of struct type `code` (`size` bytes each, aligned to `size`), packed per message."""
        self.align(size)
        self._close_blob()
        self.fmt.append(f"{count}{code}")
        self.offset += size * count

    def _close_blob(self) -> None:
        blob = b"".join(self._pending)
        self._pending = []
        if blob:
            self.fmt.append(f"{len(blob)}s")
            self.blobs.append(blob)

    def finish(self) -> tuple[struct.Struct, tuple[bytes, ...]]:
        self._close_blob()
        return struct.Struct("".join(self.fmt)), tuple(self.blobs)


@functools.lru_cache(maxsize=64)
def _joint_state_layout(frame_id: str, names: tuple[str, ...], n_pos: int, n_vel: int, n_eff: int
                        ) -> tuple[struct.Struct, tuple[bytes, ...]]:
    layout = _Layout()
    layout.numbers("i", 4)  # stamp.sec
    layout.numbers("I", 4)  # stamp.nanosec
    layout.string(frame_id)
    layout.u32(len(names))
    for name in names:
        layout.string(name)
    for count in (n_pos, n_vel, n_eff):
        layout.u32(count)
        if count:
            layout.numbers("d", 8, count)
    return layout.finish()


def encode_joint_state(ns: int, names: Sequence[str], positions: Sequence[float],
                       velocities: Sequence[float] = (), efforts: Sequence[float] = (), frame_id: str = "") -> bytes:
    """sensor_msgs/msg/JointState with the header stamp `ns` (integer nanoseconds)."""
    pos, vel, eff = list(positions), list(velocities), list(efforts)
    struct_, blobs = _joint_state_layout(frame_id, tuple(names), len(pos), len(vel), len(eff))
    # The blobs sit between number groups: [hdr] sec nsec [frame, names, len] pos [len] vel [len] eff
    args: list = [blobs[0], ns // 1_000_000_000, ns % 1_000_000_000]
    groups = [g for g in (pos, vel, eff) if g]
    for blob, group in zip(blobs[1:], groups, strict=False):
        args.append(blob)
        args.extend(group)
    if len(blobs) > len(groups) + 1:  # an empty array at the end leaves its length as a trailing blob
        args.append(blobs[-1])
    return struct_.pack(*args)


@functools.lru_cache(maxsize=64)
def _tf_layout(parents: tuple[str, ...], children: tuple[str, ...]) -> tuple[struct.Struct, tuple[bytes, ...]]:
    layout = _Layout()
    layout.u32(len(parents))
    for parent, child in zip(parents, children, strict=True):
        layout.numbers("i", 4)  # header.stamp.sec
        layout.numbers("I", 4)  # header.stamp.nanosec
        layout.string(parent)
        layout.string(child)
        layout.numbers("d", 8, 7)  # translation x y z, rotation x y z w
    return layout.finish()


def encode_tf_message(ns: int, parents: Sequence[str], children: Sequence[str],
                      values: Sequence[Sequence[float]]) -> bytes:
    """tf2_msgs/msg/TFMessage: frame i is `children[i]` in `parents[i]`, `values[i]` = (x, y, z, qx, qy, qz, qw)
    in m, all stamped `ns` (integer nanoseconds)."""
    struct_, blobs = _tf_layout(tuple(parents), tuple(children))
    sec, nanosec = ns // 1_000_000_000, ns % 1_000_000_000
    # Blobs: [header + count], then per frame [names + padding]; the stamp follows the count / previous frame.
    args: list = [blobs[0]]
    for blob, row in zip(blobs[1:], values, strict=True):
        args.append(sec)
        args.append(nanosec)
        args.append(blob)
        args.extend(row)
    return struct_.pack(*args)


@functools.lru_cache(maxsize=16)
def _tick_layout(status: str) -> tuple[struct.Struct, tuple[bytes, ...]]:
    layout = _Layout()
    layout.numbers("i", 4)  # stamp.sec
    layout.numbers("I", 4)  # stamp.nanosec
    layout.numbers("Q", 8)  # tick
    layout.string(status)
    return layout.finish()


def encode_tick(ns: int, tick: int, status: str) -> bytes:
    """soma_msgs/msg/Tick (one per root tick: the third per-tick channel)."""
    struct_, (header, text) = _tick_layout(status)
    return struct_.pack(header, ns // 1_000_000_000, ns % 1_000_000_000, tick, text)
