"""ROS 2 message definitions as `ros2msg` schema texts: the standard types we log and our `soma_msgs`.

Each type's .msg text lies in a file (`ros2_msgs/<pkg>/msg/<Type>.msg` for the standard ROS 2 Jazzy types,
`soma_msgs/msg/<Type>.msg` for ours); a schema is the type's own text followed by every type it uses, each
after a `MSG: pkg/Type` line and a line of 80 '=' (the layout rosbag2 writes and every reader expects).
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

_HERE = Path(__file__).resolve().parent
_SEPARATOR = "=" * 80

# Primitive field types of the ROS 2 interface definition language; any other type names a message.
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z0-9_/]+)")


def msg_path(type_name: str) -> Path:
    """The .msg file of a type given as `pkg/Type` or `pkg/msg/Type`."""
    pkg, name = _split(type_name)
    if pkg == "soma_msgs":
        return _HERE / "soma_msgs" / "msg" / f"{name}.msg"
    return _HERE / "ros2_msgs" / pkg / "msg" / f"{name}.msg"


@functools.cache
def own_definition(type_name: str) -> str:
    """The type's own .msg text (comments kept, no dependencies)."""
    path = msg_path(type_name)
    if not path.is_file():
        raise KeyError(f"no message definition for {type_name!r} (looked for {path})")
    return path.read_text()


def field_types(type_name: str) -> list[str]:
    """The message types (as `pkg/Type`) that the type's fields use, in field order, without repeats."""
    pkg, _ = _split(type_name)
    found: list[str] = []
    for line in own_definition(type_name).splitlines():
        line = line.split("#", 1)[0].strip()
        match = _FIELD_TYPE.match(line)
        if match is None:
            continue
        base = re.sub(r"\[.*$", "", match.group(1)).split("<=")[0]
        if base in _PRIMITIVES:
            continue
        nested = base if "/" in base else f"{pkg}/{base}"
        if nested == "Header":
            nested = "std_msgs/Header"
        nested = "/".join(_split(nested))
        if nested not in found:
            found.append(nested)
    return found


@functools.cache
def schema_text(type_name: str) -> str:
    """The full `ros2msg` schema of a type: its own text, then each dependency once, depth first."""
    root = "/".join(_split(type_name))
    ordered: list[str] = []

    def visit(name: str) -> None:
        for dep in field_types(name):
            if dep != root and dep not in ordered:
                ordered.append(dep)
                visit(dep)

    visit(root)
    parts = [own_definition(root).strip()]
    for dep in ordered:
        parts.append(f"{_SEPARATOR}\nMSG: {dep}\n{own_definition(dep).strip()}")
    return "\n".join(parts) + "\n"


def ros2_type_name(type_name: str) -> str:
    """The schema name ROS 2 tools expect: `pkg/msg/Type`."""
    pkg, name = _split(type_name)
    return f"{pkg}/msg/{name}"


def _split(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise KeyError(f"not a message type name: {type_name!r} (expected pkg/Type or pkg/msg/Type)")
