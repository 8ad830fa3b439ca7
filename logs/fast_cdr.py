"""Fast CDR encoders for the two high-rate channels (/joint_states, /tf), byte-identical to mcap-ros2-support's.

mcap-ros2-support's generic encoder interprets the schema field by field (about 55 us for a 6-joint
JointState and 225 us for a 6-frame TFMessage), which made these two channels most of the logger's cost. The
layouts below are fixed by the ROS 2 definitions; tests compare every byte with the library's encoder.
Every other type goes through the library.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

# CDR little-endian encapsulation header; alignment counts from the byte after it.
_HEADER = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_TRANSFORM = struct.Struct("<7d")


class _Buffer:
    """A growing CDR payload with the alignment rule of CDR (relative to the end of the header)."""

    __slots__ = ("data",)

    def __init__(self) -> None:
        self.data = bytearray(_HEADER)

    def align(self, size: int) -> None:
        pad = -(len(self.data) - 4) % size
        if pad:
            self.data += b"\0" * pad

    def u32(self, value: int) -> None:
        self.align(4)
        self.data += _U32.pack(value)

    def string(self, text: str) -> None:
        raw = text.encode("utf-8")
        self.u32(len(raw) + 1)
        self.data += raw
        self.data += b"\0"

    def time(self, stamp: dict[str, int]) -> None:
        self.align(4)
        self.data += _TIME.pack(stamp["sec"], stamp["nanosec"])

    def f64_array(self, values: Sequence[float]) -> None:
        self.u32(len(values))
        if values:
            self.align(8)
            self.data += struct.pack(f"<{len(values)}d", *values)


def encode_joint_state(msg: dict[str, Any]) -> bytes:
    """sensor_msgs/msg/JointState as built by `ros_messages.joint_state`."""
    buf = _Buffer()
    header = msg["header"]
    buf.time(header["stamp"])
    buf.string(header["frame_id"])
    names = msg["name"]
    buf.u32(len(names))
    for name in names:
        buf.string(name)
    buf.f64_array(msg["position"])
    buf.f64_array(msg["velocity"])
    buf.f64_array(msg["effort"])
    return bytes(buf.data)


def encode_tf_message(msg: dict[str, Any]) -> bytes:
    """tf2_msgs/msg/TFMessage as built by `ros_messages.tf_message`."""
    buf = _Buffer()
    transforms = msg["transforms"]
    buf.u32(len(transforms))
    for t in transforms:
        header = t["header"]
        buf.time(header["stamp"])
        buf.string(header["frame_id"])
        buf.string(t["child_frame_id"])
        tr, rot = t["transform"]["translation"], t["transform"]["rotation"]
        buf.align(8)
        buf.data += _TRANSFORM.pack(tr["x"], tr["y"], tr["z"], rot["x"], rot["y"], rot["z"], rot["w"])
    return bytes(buf.data)


FAST_ENCODERS: dict[str, Callable[[dict[str, Any]], bytes]] = {
    "sensor_msgs/msg/JointState": encode_joint_state,
    "tf2_msgs/msg/TFMessage": encode_tf_message,
}
