"""The fast encoders of /joint_states and /tf give exactly the bytes of mcap-ros2-support's encoder, for any
layout (names, array lengths) and values."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from mcap_ros2._dynamic import serialize_dynamic

from logs import ros_messages as rm
from logs.fast_cdr import encode_joint_state, encode_tf_message, encode_tick
from logs.records import Transform
from logs.schemas import schema_text

_JS = serialize_dynamic("sensor_msgs/msg/JointState", schema_text("sensor_msgs/JointState"))[
    "sensor_msgs/msg/JointState"]
_TICK = serialize_dynamic("soma_msgs/msg/Tick", schema_text("soma_msgs/Tick"))["soma_msgs/msg/Tick"]
_TF = serialize_dynamic("tf2_msgs/msg/TFMessage", schema_text("tf2_msgs/TFMessage"))["tf2_msgs/msg/TFMessage"]

names = st.text(st.characters(codec="utf-8", exclude_characters="\0"), max_size=12)
floats = st.floats(allow_nan=False, width=64)
stamps = st.integers(0, 2**31 * 10**9 - 1)  # builtin_interfaces/Time.sec is int32


@given(stamps, st.lists(names, max_size=7), st.data())
def test_joint_state_bytes_match_the_library(ns: int, joint_names: list[str], data: st.DataObject) -> None:
    n = len(joint_names)
    pos = data.draw(st.lists(floats, min_size=n, max_size=n))
    vel = data.draw(st.one_of(st.none(), st.lists(floats, min_size=n, max_size=n)))
    eff = data.draw(st.one_of(st.none(), st.lists(floats, min_size=n, max_size=n)))
    msg = rm.joint_state(ns, joint_names, pos, vel, eff)
    assert encode_joint_state(ns, joint_names, pos, vel or (), eff or ()) == _JS(msg)


@given(stamps, st.lists(st.tuples(names, names, st.tuples(floats, floats, floats),
                                  st.tuples(floats, floats, floats, floats)), max_size=6))
def test_tf_message_bytes_match_the_library(ns: int, frames: list[tuple]) -> None:
    msg = rm.tf_message(ns, [Transform(p, c, t, r) for p, c, t, r in frames])
    encoded = encode_tf_message(ns, [p for p, *_ in frames], [c for _, c, *_ in frames], [(*t, *r) for *_, t, r in frames])
    assert encoded == _TF(msg)


@given(stamps, st.integers(0, 2**64 - 1), names)
def test_tick_bytes_match_the_library(ns: int, tick: int, status: str) -> None:
    assert encode_tick(ns, tick, status) == _TICK(rm.tick(ns, tick, status))
