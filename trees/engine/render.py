"""Tree rendering as pure functions of (structure, statuses): Unicode/ASCII text and Graphviz DOT."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from trees.engine.status import Status
from trees.engine.tree import NodeInfo

_UNICODE_MARKS = {Status.IDLE: "·", Status.RUNNING: "▶", Status.SUCCESS: "✔", Status.FAILURE: "✘"}
_ASCII_MARKS = {Status.IDLE: "-", Status.RUNNING: ">", Status.SUCCESS: "+", Status.FAILURE: "x"}
_UNICODE_BRANCHES = ("├── ", "└── ", "│   ", "    ")
_ASCII_BRANCHES = ("|-- ", "`-- ", "|   ", "    ")
_ANSI = {Status.IDLE: "\033[2m", Status.RUNNING: "\033[33m", Status.SUCCESS: "\033[32m", Status.FAILURE: "\033[31m"}
_ANSI_RESET = "\033[0m"
_DOT_FILL = {Status.IDLE: "white", Status.RUNNING: "gold", Status.SUCCESS: "palegreen", Status.FAILURE: "salmon"}
_DOT_SHAPE = {"condition": "ellipse", "action": "box", "control": "box", "decorator": "hexagon"}


def _children_of(structure: Sequence[NodeInfo]) -> dict[int | None, list[NodeInfo]]:
    children: dict[int | None, list[NodeInfo]] = {}
    for info in structure:
        children.setdefault(info.parent_id, []).append(info)
    return children


def _label(info: NodeInfo, show_params: bool) -> str:
    text = info.name if info.name == info.type_name else f"{info.name} ({info.type_name})"
    if show_params and info.params:
        shown = ", ".join(f"{k}={_short(v)}" for k, v in info.params.items() if v is not None)
        if shown:
            text += f" [{shown}]"
    return text


def _short(value: Any) -> str:
    text = repr(value) if not isinstance(value, str) else value
    return text if len(text) <= 30 else text[:27] + "..."


def render_tree(
    structure: Sequence[NodeInfo],
    statuses: Mapping[int, Status] | None = None,
    *,
    unicode: bool = True,
    color: bool = False,
    show_params: bool = False,
) -> str:
    """The tree as indented text, one node per line with its status mark (IDLE when unknown)."""
    statuses = statuses or {}
    marks = _UNICODE_MARKS if unicode else _ASCII_MARKS
    tee, elbow, pipe, blank = _UNICODE_BRANCHES if unicode else _ASCII_BRANCHES
    children = _children_of(structure)
    lines: list[str] = []

    def emit(info: NodeInfo, prefix: str, branch: str, child_prefix: str) -> None:
        status = statuses.get(info.id, Status.IDLE)
        line = f"{marks[status]} {_label(info, show_params)}"
        if color:
            line = f"{_ANSI[status]}{line}{_ANSI_RESET}"
        lines.append(prefix + branch + line)
        kids = children.get(info.id, [])
        for i, kid in enumerate(kids):
            last = i == len(kids) - 1
            emit(kid, prefix + child_prefix, elbow if last else tee, blank if last else pipe)

    for root in children.get(None, []):
        emit(root, "", "", "")
    return "\n".join(lines)


def _dot_quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def to_dot(
    structure: Sequence[NodeInfo],
    statuses: Mapping[int, Status] | None = None,
    *,
    title: str = "tree",
    show_params: bool = True,
) -> str:
    """Graphviz DOT text of the tree; nodes are filled by status when `statuses` is given."""
    statuses = statuses or {}
    lines = [
        f"digraph {_dot_quote(title)} {{",
        "  rankdir=TB;",
        '  node [fontname="Helvetica", fontsize=10, style=filled, fillcolor=white];',
    ]
    for info in structure:
        label = info.type_name if info.name == info.type_name else f"{info.type_name}\n{info.name}"
        if show_params and info.params:
            label += "\n" + "\n".join(f"{k}={_short(v)}" for k, v in info.params.items() if v is not None)
        status = statuses.get(info.id)
        fill = _DOT_FILL[status] if status is not None else "white"
        shape = _DOT_SHAPE.get(info.kind, "box")
        style = "filled,rounded" if info.kind == "control" else "filled"
        lines.append(
            f"  n{info.id} [label={_dot_quote(label)}, shape={shape}, style={_dot_quote(style)}, "
            f"fillcolor={fill}, tooltip={_dot_quote(info.path)}];"
        )
    for info in structure:
        if info.parent_id is not None:
            lines.append(f"  n{info.parent_id} -> n{info.id};")
    lines.append("}")
    return "\n".join(lines) + "\n"
