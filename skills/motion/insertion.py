"""Insertion feasibility: which grasps let the fingers descend with the piece to its target placement, close
and open there, and retreat, without touching the cubes already placed or the fixture; and the `graspable`
predicate the policy's action mask takes.

Frame: the figure's cell frame in metres (cell (0, 0, 0) spans [0, 0.025]^3, the table top is z = 0).
The piece's own vertical path into its cells (no placed cube above it) is the assembly-order check of
world_model.puzzle, not repeated here.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import cache, lru_cache

import numpy as np

from skills.motion.grasps import (
    CUBE,
    RELEASE_GAP,
    Grasp,
    boxes_overlap,
    cell_boxes,
    stable_classes,
    tool_boxes,
    top_down_grasps,
    world_boxes,
)
from skills.motion.regrasp import target_classes
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.puzzle.pieces import piece_by_name
from world_model.puzzle.rotations import orientations

Cell = tuple[int, int, int]


def fixture_boxes(layout: CellLayout = DEFAULT_LAYOUT) -> np.ndarray:
    """The L-shaped fixture along the -x and -y sides of cell (0, 0, 0), as boxes in the figure frame."""
    s, t, h = layout.cube_size, layout.fixture_thickness, layout.fixture_height
    return np.array([
        [[-t, -t, 0.0], [0.0, 3 * s, h]],
        [[0.0, -t, 0.0], [3 * s, 0.0, h]],
    ])


def grasp_clear_at_target(grasp: Grasp, anchor: Cell, obstacles: np.ndarray) -> bool:
    """Whether a grasp (defined on the orientation's normalised cells) at `anchor` keeps every gripper part
    clear of the obstacle boxes while descending closed, opening, and retreating open."""
    rotation = grasp.tool_rotation()
    position = (np.asarray(grasp.tcp) + np.asarray(anchor, dtype=float)) * CUBE
    carrying = world_boxes(tool_boxes(grasp.width), rotation, position, sweep_up=True)
    if boxes_overlap(carrying, obstacles):
        return False
    released = world_boxes(tool_boxes(grasp.width + 2 * RELEASE_GAP), rotation, position, sweep_up=True)
    return not boxes_overlap(released, obstacles)


@cache
def _grasp_volumes(letter: str, orientation: int) -> tuple[tuple[Grasp, ...], np.ndarray]:
    """The orientation's grasps and, per grasp, the boxes its gripper sweeps (carrying closed, releasing open),
    relative to the anchor: shape (grasps, parts, 2, 3)."""
    if not target_classes(letter, orientation) & set(stable_classes(letter)):
        return (), np.zeros((0, 8, 2, 3))
    shape = orientations(piece_by_name(letter).cells)[orientation]
    grasps = top_down_grasps(shape)
    volumes = [np.concatenate([
        world_boxes(tool_boxes(g.width), g.tool_rotation(), np.asarray(g.tcp) * CUBE, sweep_up=True),
        world_boxes(tool_boxes(g.width + 2 * RELEASE_GAP), g.tool_rotation(), np.asarray(g.tcp) * CUBE, sweep_up=True),
    ]) for g in grasps]
    return grasps, np.array(volumes).reshape(len(grasps), -1, 2, 3)


def insertion_grasps(letter: str, orientation: int, anchor: Cell, placed_cells: Iterable[Cell],
                     layout: CellLayout = DEFAULT_LAYOUT) -> tuple[Grasp, ...]:
    """Grasps of a piece, lying in its target orientation's rest class, that can insert it at `anchor`
    without touching placed cubes or the fixture; empty when that class cannot rest stably on the table."""
    grasps, volumes = _grasp_volumes(letter, orientation)
    if not grasps:
        return ()
    obstacles = np.concatenate([cell_boxes(list(placed_cells)).reshape(-1, 2, 3), fixture_boxes(layout)])
    obstacles = obstacles - np.asarray(anchor, dtype=float) * CUBE  # into the anchor's frame
    lo = np.maximum(volumes[:, :, None, 0, :], obstacles[None, None, :, 0, :])
    hi = np.minimum(volumes[:, :, None, 1, :], obstacles[None, None, :, 1, :])
    blocked = np.any(np.all(lo < hi, axis=-1), axis=(1, 2))
    return tuple(g for g, b in zip(grasps, blocked, strict=True) if not b)


@cache
def _reach_box(letter: str, orientation: int) -> tuple[Cell, Cell]:
    """Cell-index bounds (relative to the anchor) of every cube the orientation's grasps could touch."""
    _, volumes = _grasp_volumes(letter, orientation)
    if len(volumes) == 0:
        return (0, 0, 0), (-1, -1, -1)
    lo = np.floor(volumes[:, :, 0, :].min(axis=(0, 1)) / CUBE).astype(int)
    hi = np.floor(np.minimum(volumes[:, :, 1, :].max(axis=(0, 1)), 10.0) / CUBE).astype(int)
    return tuple(int(v) for v in lo), tuple(int(v) for v in hi)


@lru_cache(maxsize=200_000)
def _graspable_cached(letter: str, orientation: int, anchor: Cell, nearby: frozenset[Cell]) -> bool:
    return bool(insertion_grasps(letter, orientation, anchor, nearby))


def graspable(placement, placed_cells: Iterable[Cell]) -> bool:
    """The action-mask predicate: some grasp can insert this placement (piece, orientation, anchor) straight
    down into the partial assembly `placed_cells` with the fingers clear of it and of the fixture.
    Cached on the placed cells a finger could reach, so repeated masks cost a set lookup."""
    ax, ay, az = anchor = tuple(int(v) for v in placement.anchor)
    (lx, ly, lz), (hx, hy, hz) = _reach_box(placement.piece, placement.orientation)
    nearby = frozenset(c for c in placed_cells
                       if lx <= c[0] - ax <= hx and ly <= c[1] - ay <= hy and lz <= c[2] - az <= hz)
    return _graspable_cached(placement.piece, placement.orientation, anchor, nearby)


GraspablePredicate = Callable[[object, Iterable[Cell]], bool]
