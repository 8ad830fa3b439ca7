"""The embedded message definitions: standard ones match ROS 2 Jazzy, ours parse, schemas are complete."""

from __future__ import annotations

import re

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from logs import topics as tp
from logs.schemas import field_types, ros2_type_name, schema_text

STANDARD = sorted({t.type for t in tp.ALL_TOPICS if not t.type.startswith("soma_msgs/")})
OURS = sorted({t.type for t in tp.ALL_TOPICS if t.type.startswith("soma_msgs/")})


def _sections(text: str) -> dict[str, list[str]]:
    """Schema text -> {type: field lines without comments or blank lines}."""
    out: dict[str, list[str]] = {}
    name = "root"
    for part in re.split(r"^={3,}$", text, flags=re.MULTILINE):
        lines = [ln.split("#", 1)[0].strip() for ln in part.strip().splitlines()]
        lines = [ln for ln in lines if ln]
        if lines and lines[0].startswith("MSG:"):
            name = lines[0].split()[1]
            lines = lines[1:]
        out[name] = lines
    return out


@pytest.mark.parametrize("type_name", STANDARD)
def test_standard_schema_matches_ros2_jazzy(type_name: str) -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    expected, _ = store.generate_msgdef(ros2_type_name(type_name), ros_version=2)
    ours = _sections(schema_text(type_name))
    theirs = _sections(expected)
    assert ours["root"] == theirs["root"]
    assert {k: v for k, v in ours.items() if k != "root"} == {k: v for k, v in theirs.items() if k != "root"}


@pytest.mark.parametrize("type_name", OURS)
def test_soma_msgs_parse_with_an_independent_parser(type_name: str) -> None:
    text = schema_text(type_name)
    types = get_types_from_msg(text, ros2_type_name(type_name))
    assert ros2_type_name(type_name) in types
    # Every nested message type of the schema is defined in the same text.
    for dep in field_types(type_name):
        assert f"MSG: {dep}\n" in text


def test_field_types_follow_nesting() -> None:
    assert field_types("soma_msgs/WorldSnapshot") == [
        "builtin_interfaces/Time", "soma_msgs/PlacedPiece", "soma_msgs/PieceTrack", "soma_msgs/KeyValue"]
    assert field_types("geometry_msgs/Point") == []
    with pytest.raises(KeyError, match="no message definition"):
        schema_text("soma_msgs/DoesNotExist")
