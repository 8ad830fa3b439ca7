"""Which piece is a segment, by geometry: quantise the segment onto its own cube lattice as a grid of column
heights seen from above, match that grid against every orientation of every piece, and turn each match into
an initial 6-D pose for registration.

Pieces at rest on the table stand on a cube face, so a cube axis is vertical and the lattice needs only a yaw
(from the minimum-area rectangle of the footprint, exact modulo 90 deg for polycube outlines) and a corner.
Cells the camera did not see (occluded or out of view) are wildcards, so partly hidden pieces still match;
cells where the table is visible must be empty.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from skills.perception.piece_models import PieceModel
from skills.perception.rigid import make_transform
from skills.perception.table_plane import Plane

UNKNOWN = -1
_INTERIOR = 0.2  # fraction of a cell ignored at each border when reading its height
_PAD = 2  # cells of context around the observed footprint (a piece is at most 3 cubes long)


@dataclass(frozen=True)
class ObservedGrid:
    """Column heights of a segment on its lattice (cubes; 0 = table seen, -1 = not seen) and the lattice frame
    (origin at grid cell (0, 0)'s corner on the table, z along the table normal) in the base frame."""

    heights: np.ndarray
    lattice_to_base: np.ndarray


@dataclass(frozen=True)
class Hypothesis:
    """A piece orientation placed on the observed grid, with its initial pose (model -> base)."""

    letter: str
    orientation: int
    pose: np.ndarray
    matched: int
    mismatched: int


def _plane_axes(plane: Plane) -> np.ndarray:
    n = plane.normal
    e1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
    e1 /= np.linalg.norm(e1)
    return np.column_stack([e1, np.cross(n, e1), n])


@dataclass(frozen=True)
class TableRaster:
    """Where the table top was seen: a boolean raster over in-plane coordinates (cells of `resolution` m)."""

    seen: np.ndarray
    origin: np.ndarray
    resolution: float

    def seen_at(self, uv: np.ndarray) -> np.ndarray:
        """Whether the table was seen at each in-plane position (N, 2)."""
        index = np.floor((uv - self.origin) / self.resolution).astype(int)
        inside = np.all((index >= 0) & (index < self.seen.shape), axis=1)
        result = np.zeros(len(uv), dtype=bool)
        result[inside] = self.seen[index[inside, 0], index[inside, 1]]
        return result


def table_raster(table_points: np.ndarray, plane: Plane, resolution: float = 0.004) -> TableRaster:
    """Rasterise the table points (base frame) in the plane's own coordinates."""
    uv = (table_points @ _plane_axes(plane))[:, :2]
    origin = uv.min(axis=0) - resolution
    index = np.floor((uv - origin) / resolution).astype(int)
    seen = np.zeros(tuple(index.max(axis=0) + 2), dtype=bool)
    seen[index[:, 0], index[:, 1]] = True
    return TableRaster(seen, origin, resolution)


def observe_grid(
    points: np.ndarray, plane: Plane, cube_size: float, table: TableRaster | None = None
) -> ObservedGrid:
    """Quantise a segment's base-frame points into column heights on its own lattice.

    `table` marks cells whose centre shows the table as empty; without it, cells with no segment points
    are unknown.
    """
    axes = _plane_axes(plane)
    local = points @ axes
    local[:, 2] -= plane.offset
    # The footprint comes from top-face points (heights near a whole number of cubes): side faces seen
    # at an angle and stray points from a touching neighbour would skew the rectangle and its corner.
    level = local[:, 2] / cube_size
    top_face = (np.abs(level - np.round(level)) * cube_size < 0.003) & (np.round(level) >= 1)
    footprint = local[top_face] if top_face.sum() >= 20 else local
    rect = cv2.minAreaRect(footprint[:, :2].astype(np.float32))
    yaw = np.radians(rect[2])
    c, s = np.cos(yaw), np.sin(yaw)
    planar = np.array([[c, -s], [s, c]])
    uv = local[:, :2] @ planar
    footprint_uv = footprint[:, :2] @ planar
    corner = np.percentile(footprint_uv, 0.5, axis=0)
    extent = np.percentile(footprint_uv, 99.5, axis=0) - corner
    size = np.maximum(1, np.round(extent / cube_size).astype(int))
    # Re-centre the lattice on the footprint so a slightly short or long extent splits evenly at both ends.
    corner = corner + (extent - size * cube_size) / 2 - _PAD * cube_size
    shape = size + 2 * _PAD
    cells = (uv - corner) / cube_size
    index = np.floor(cells).astype(int)
    frac = cells - index
    interior = np.all((frac > _INTERIOR) & (frac < 1 - _INTERIOR), axis=1)
    inside = np.all((index >= 0) & (index < shape), axis=1) & interior
    top = np.full(tuple(shape), -np.inf)
    np.maximum.at(top, (index[inside, 0], index[inside, 1]), local[inside, 2])
    heights = np.where(np.isfinite(top), np.round(top / cube_size), UNKNOWN).astype(np.int64)
    heights[(heights == 0)] = UNKNOWN
    if table is not None:
        centres = (np.indices(tuple(shape)).reshape(2, -1).T + 0.5) * cube_size + corner
        # The table must show at the centre and around it: one stray return between pieces is not enough.
        seen = np.ones(len(centres), dtype=bool)
        for du, dv in ((0, 0), (0.2, 0.2), (-0.2, 0.2), (0.2, -0.2), (-0.2, -0.2)):
            seen &= table.seen_at((centres + np.array([du, dv]) * cube_size) @ planar.T)
        empty = seen.reshape(tuple(shape)) & (heights == UNKNOWN)
        heights[empty] = 0
    in_plane = np.eye(3)
    in_plane[:2, :2] = planar
    rotation = axes @ in_plane
    origin = axes @ np.array([*(planar @ corner), plane.offset])
    return ObservedGrid(heights, make_transform(rotation, origin))


def match_pieces(
    grid: ObservedGrid, models: dict[str, PieceModel], max_mismatch: int = 0, max_hypotheses: int = 12
) -> list[Hypothesis]:
    """All piece orientations and offsets consistent with the grid, best first (fewest mismatched cells,
    then most matched)."""
    observed = grid.heights
    known = observed != UNKNOWN
    occupied = observed > 0
    if not occupied.any():
        return []
    rows, cols = np.nonzero(occupied)
    row_lo, row_hi, col_lo, col_hi = int(rows.min()), int(rows.max()), int(cols.min()), int(cols.max())
    height, width = observed.shape
    results: list[Hypothesis] = []
    for letter, model in models.items():
        for footprint in model.footprints:
            g = footprint.heights
            a, b = g.shape
            # Offsets where the piece covers every occupied cell's row and column range and stays on the grid.
            for dx in range(max(0, row_hi - a + 1), min(row_lo, height - a) + 1):
                for dy in range(max(0, col_hi - b + 1), min(col_lo, width - b) + 1):
                    placed = np.zeros_like(observed)
                    placed[dx : dx + a, dy : dy + b] = g
                    differs = placed != observed
                    mismatched = int(np.count_nonzero(known & differs))
                    if mismatched > max_mismatch:
                        continue
                    matched = int(np.count_nonzero(occupied & ~differs))
                    offset = make_transform(np.eye(3), [dx * model.cube_size, dy * model.cube_size, 0.0])
                    pose = grid.lattice_to_base @ offset @ footprint.model_in_lattice
                    results.append(Hypothesis(letter, footprint.orientation, pose, matched, mismatched))
    results.sort(key=lambda h: (h.mismatched, -h.matched))
    return results[:max_hypotheses]


def match_sub_footprints(grid: ObservedGrid, models: dict[str, PieceModel]) -> list[Hypothesis]:
    """Piece placements whose every column was seen at exactly the piece's height, whatever lies around
    them: candidates for one of several touching pieces. Largest first."""
    observed = grid.heights
    results: list[Hypothesis] = []
    height, width = observed.shape
    for letter, model in models.items():
        for footprint in model.footprints:
            g = footprint.heights
            a, b = g.shape
            columns = g > 0
            for dx in range(height - a + 1):
                for dy in range(width - b + 1):
                    window = observed[dx : dx + a, dy : dy + b]
                    if not np.array_equal(window[columns], g[columns]):
                        continue
                    offset = make_transform(np.eye(3), [dx * model.cube_size, dy * model.cube_size, 0.0])
                    pose = grid.lattice_to_base @ offset @ footprint.model_in_lattice
                    results.append(Hypothesis(letter, footprint.orientation, pose, int(columns.sum()), 0))
    results.sort(key=lambda h: -h.matched)
    return results


def decompose(grid: ObservedGrid, models: dict[str, PieceModel], max_pieces: int = 3,
              max_covers: int = 8) -> list[list[Hypothesis]]:
    """Ways to explain every occupied column of the grid by 2..max_pieces distinct pieces side by side, each
    showing all its columns at exactly its heights (an exact cover of the occupied cells)."""
    occupied = {tuple(c) for c in np.argwhere(grid.heights > 0)}
    cells_of: list[tuple[Hypothesis, frozenset]] = []
    for hypothesis in match_sub_footprints(grid, models):
        model = models[hypothesis.letter]
        footprint = model.footprints[hypothesis.orientation]
        # Recover the offset from the pose: the lattice position of the footprint's corner.
        corner = np.linalg.solve(grid.lattice_to_base[:3, :3], hypothesis.pose[:3, 3] - grid.lattice_to_base[:3, 3])
        corner -= footprint.model_in_lattice[:3, 3]
        dx, dy = (int(round(v / model.cube_size)) for v in corner[:2])
        columns = frozenset((dx + i, dy + j) for i, j in np.argwhere(footprint.heights > 0))
        cells_of.append((hypothesis, columns))
    covers: list[list[Hypothesis]] = []

    def search(uncovered: frozenset, chosen: list[tuple[Hypothesis, frozenset]]) -> None:
        if len(covers) >= max_covers:
            return
        if not uncovered:
            if len(chosen) >= 2:
                covers.append([h for h, _ in chosen])
            return
        if len(chosen) == max_pieces:
            return
        target = min(uncovered)
        letters = {h.letter for h, _ in chosen}
        for hypothesis, columns in cells_of:
            if target in columns and columns <= uncovered and hypothesis.letter not in letters:
                search(uncovered - columns, [*chosen, (hypothesis, columns)])

    search(frozenset(occupied), [])
    return covers
