"""Target figures: the cube, and figures read from YAML as a list of cells or as ASCII layers, with
validation that says what is wrong and where.

YAML format (see README.md): `name`, optional `description`, and exactly one of
`cells: [[x, y, z], ...]` or `layers: [block, ...]` where each block is one layer, bottom first (z = 0);
in a block, line j is y = j and character i is x = i, `#` is a cell and `.` or a space is empty.
x and y are shifted to start at 0; z is kept, because z = 0 is the floor.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import yaml

from world_model.puzzle.pieces import PIECES
from world_model.puzzle.placements import Cell, zyx_key

FIGURE_CELLS = sum(p.size for p in PIECES)
_NAMED_DIR = "figures"


class FigureError(ValueError):
    """A figure that cannot be used, with a one-line message naming the source (and line) and the problem."""


@dataclass(frozen=True, slots=True)
class Figure:
    """A named target figure: its cells in (z, y, x) order, z = 0 being the floor."""

    name: str
    cells: tuple[Cell, ...]
    description: str = ""

    @property
    def size(self) -> tuple[int, int, int]:
        """Bounding-box extent (nx, ny, nz) in cells."""
        return tuple(max(c[k] for c in self.cells) - min(c[k] for c in self.cells) + 1 for k in range(3))


CUBE = Figure(
    "cube",
    tuple(sorted(((x, y, z) for x in range(3) for y in range(3) for z in range(3)), key=zyx_key)),
    "the 3x3x3 Soma cube",
)


def _parts(cells: set[Cell]) -> list[set[Cell]]:
    """Face-connected components, largest first."""
    left, parts = set(cells), []
    while left:
        stack = [left.pop()]
        part = set(stack)
        while stack:
            x, y, z = stack.pop()
            for n in (
                (x + 1, y, z),
                (x - 1, y, z),
                (x, y + 1, z),
                (x, y - 1, z),
                (x, y, z + 1),
                (x, y, z - 1),
            ):
                if n in left:
                    left.remove(n)
                    part.add(n)
                    stack.append(n)
        parts.append(part)
    return sorted(parts, key=len, reverse=True)


def figure_from_cells(
    cells: Iterable[Cell], name: str = "figure", source: str = "<cells>", lines: list[int] | None = None
) -> Figure:
    """Validate cells (count, duplicates, floor, connectivity) and build a Figure; FigureError if invalid."""
    cells = [tuple(c) for c in cells]
    where = (lambda k: f"{source}:{lines[k]}") if lines else (lambda k: source)
    seen: dict[Cell, int] = {}
    for k, cell in enumerate(cells):
        if cell in seen:
            first = f"line {lines[seen[cell]]}" if lines else f"entry {seen[cell] + 1}"
            raise FigureError(f"{where(k)}: duplicate cell {cell} (first given on {first})")
        seen[cell] = k
    for k, cell in enumerate(cells):
        if cell[2] < 0:
            raise FigureError(f"{where(k)}: cell {cell} is below the floor; expected z >= 0")
    if len(cells) != FIGURE_CELLS:
        raise FigureError(
            f"{source}: figure {name!r} has {len(cells)} cells; expected exactly {FIGURE_CELLS} (the seven pieces)"
        )
    lowest = min(c[2] for c in cells)
    if lowest > 0:
        raise FigureError(
            f"{source}: figure {name!r} cannot rest on the floor: its lowest cell is at z = {lowest}, expected z = 0"
        )
    parts = _parts(set(cells))
    if len(parts) > 1:
        stray = min(parts[1], key=zyx_key)
        raise FigureError(
            f"{source}: figure {name!r} is not connected: {len(parts)} parts of {', '.join(str(len(p)) for p in parts)} "
            f"cells (a second part contains {stray})"
        )
    x0, y0 = min(c[0] for c in cells), min(c[1] for c in cells)
    moved = sorted(((x - x0, y - y0, z) for x, y, z in cells), key=zyx_key)
    return Figure(name, tuple(moved))


def _layer_cells(blocks: list, source: str, nodes: list[yaml.Node]) -> tuple[list[Cell], list[int]]:
    cells: list[Cell] = []
    lines: list[int] = []
    for z, (block, node) in enumerate(zip(blocks, nodes, strict=True)):
        line0 = node.start_mark.line + 1
        if not isinstance(block, str):
            raise FigureError(
                f"{source}:{line0}: layer {z + 1} is {type(block).__name__}; expected a block of text"
            )
        rows = block.splitlines()
        # A block scalar (| or >) starts on the line after its indicator.
        offset = 1 if getattr(node, "style", None) in ("|", ">") else 0
        for y, row in enumerate(rows):
            for x, char in enumerate(row):
                if char == "#":
                    cells.append((x, y, z))
                    lines.append(line0 + offset + y)
                elif char not in ". ":
                    raise FigureError(
                        f"{source}:{line0 + offset + y}: layer {z + 1} has {char!r} at column {x + 1}; "
                        "expected '#' for a cell or '.' / space for empty"
                    )
    return cells, lines


def parse_figure(text: str, source: str = "<text>") -> Figure:
    """A validated Figure from YAML text (cells or layers); FigureError with file:line on bad input."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f":{mark.line + 1}" if mark is not None else ""
        raise FigureError(f"{source}{at}: not valid YAML ({getattr(exc, 'problem', None) or exc})") from None
    if not isinstance(data, dict):
        raise FigureError(
            f"{source}: expected a mapping with 'name' and 'cells' or 'layers', found {type(data).__name__}"
        )
    nodes = {k.value: v for k, v in root.value}
    name = str(data.get("name") or Path(source).stem)
    description = str(data.get("description") or "")
    unknown = sorted(str(k) for k in data if k not in ("name", "description", "cells", "layers"))
    if unknown:
        line = next(k.start_mark.line + 1 for k, _ in root.value if k.value == unknown[0])
        raise FigureError(
            f"{source}:{line}: unknown key {unknown[0]!r}; expected name, description, cells or layers"
        )
    if ("cells" in data) == ("layers" in data):
        raise FigureError(f"{source}: figure {name!r} needs exactly one of 'cells' or 'layers'")
    key = "cells" if "cells" in data else "layers"
    items, node = data[key], nodes[key]
    if not isinstance(items, list) or not items:
        raise FigureError(f"{source}:{node.start_mark.line + 1}: '{key}' must be a non-empty list")
    item_lines = [n.start_mark.line + 1 for n in node.value]
    if key == "cells":
        for item, line in zip(items, item_lines, strict=True):
            if not (isinstance(item, list) and len(item) == 3 and all(type(v) is int for v in item)):
                raise FigureError(f"{source}:{line}: cell {item!r} is not a list of three integers [x, y, z]")
        cells, lines = [tuple(i) for i in items], item_lines
    else:
        cells, lines = _layer_cells(items, source, node.value)
        if items and not any(c[2] == 0 for c in cells):
            raise FigureError(
                f"{source}:{item_lines[0]}: figure {name!r} cannot rest on the floor: the bottom layer is empty"
            )
    figure = figure_from_cells(cells, name, source, lines)
    return Figure(figure.name, figure.cells, description)


def load_figure(path: str | Path) -> Figure:
    """Read and validate a figure YAML file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise FigureError(f"{path}: cannot read the figure file ({exc.strerror})") from None
    return parse_figure(text, str(path))


def named_figures() -> tuple[str, ...]:
    """Names of the figures shipped with the package (plus 'cube')."""
    folder = resources.files(__package__).joinpath(_NAMED_DIR)
    names = {Path(f.name).stem for f in folder.iterdir() if f.name.endswith(".yaml")}
    return tuple(sorted(names | {"cube"}))


def named_figure(name: str) -> Figure:
    """A shipped figure by name; FigureError listing the known names when there is none."""
    if name == "cube":
        return CUBE
    resource = resources.files(__package__).joinpath(_NAMED_DIR, f"{name}.yaml")
    if not resource.is_file():
        raise FigureError(f"unknown figure {name!r}; shipped figures: {', '.join(named_figures())}")
    return parse_figure(resource.read_text(encoding="utf-8"), f"{_NAMED_DIR}/{name}.yaml")


def render_layers(cells_to_char: dict[Cell, str], empty: str = ".") -> str:
    """ASCII layers, bottom first, side by side: each layer's line j is y = j, character i is x = i."""
    xs = [c[0] for c in cells_to_char]
    ys = [c[1] for c in cells_to_char]
    zs = [c[2] for c in cells_to_char]
    width = max(max(xs) - min(xs) + 1, len(f"z={max(zs)}"))
    blocks = []
    for z in range(min(zs), max(zs) + 1):
        rows = [f"z={z}".ljust(width)]
        for y in range(min(ys), max(ys) + 1):
            row = "".join(cells_to_char.get((x, y, z), empty) for x in range(min(xs), max(xs) + 1))
            rows.append(row.ljust(width))
        blocks.append(rows)
    return "\n".join("   ".join(block[j] for block in blocks).rstrip() for j in range(len(blocks[0])))
