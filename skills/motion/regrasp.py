"""Regrasp planning: a breadth-first search over rest classes of a piece, with pick, rotate-about-vertical and
tilted-place transitions, to the fewest regrasps that let the final insertion go straight down.

Carrying a piece top-down only turns it about the vertical, so the piece can be inserted in a target
orientation iff its rest class (which face points down) is the target's. A tilted place turns it by +-90 deg
about the grasp's closing axis: the hand tilts until the tool z is horizontal and sets the piece down on the
regrasp stand (cell_layout.regrasp_stand), released 2 mm above its top, where it lands in another class. The
edge exists when the piece rests stably on the stand's top and every gripper part below the top passes beside
the stand (skills.motion.stand); each edge costs one regrasp.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from functools import cache

import numpy as np

from skills.motion.grasps import (
    CUBE,
    RELEASE_GAP,
    Grasp,
    rest_cells,
    rest_classes,
    stable_classes,
    top_down_grasps,
)
from skills.motion.stand import stand_set_down
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.puzzle.pieces import piece_by_name
from world_model.puzzle.rotations import ROTATIONS, normalize, orientations, rotate
from world_model.robot.posx import rot_x, rot_y

RestClass = tuple[int, int, int]
STAND_RELEASE = 0.002  # m above the stand's top where a tilted place opens the fingers


@dataclass(frozen=True, slots=True)
class TiltedPlace:
    """One regrasp: pick the piece in `rotation` with `grasp`, tilt by `angle` about the closing axis and set it
    down on the stand; it then lies as `new_rotation` (index into ROTATIONS) with the TCP at `place_tcp` (cube
    units, in the new rest's cell frame), the tool rotated by `tool_rotation`, and the TCP at `stand_tcp` (m, in
    the stand's top frame with world axes) when the piece's yaw is 0."""

    rotation: int
    grasp: Grasp
    angle: float
    new_rotation: int
    place_tcp: tuple[float, float, float]
    tool_rotation: np.ndarray
    drop: float  # m: the piece is released this far above the stand's top
    stand_tcp: np.ndarray


def _rotation_index(matrix: np.ndarray) -> int:
    for index, rotation in enumerate(ROTATIONS):
        if np.array_equal(rotation, matrix):
            return index
    raise ValueError("not a cube rotation")


def _axis_rotation(axis: int, angle: float) -> np.ndarray:
    return rot_x(angle) if axis == 0 else rot_y(angle)


def tilted_places(letter: str, rotation_index: int, layout: CellLayout = DEFAULT_LAYOUT) -> list[TiltedPlace]:
    """Every tilted place from a rest: each top-down grasp, tilted by +-90 deg about its closing axis, that
    sets the piece down stably on the stand with the gripper beside it."""
    cells = rest_cells(letter, rotation_index)
    stable = set(stable_classes(letter))
    rotated_cells = rotate(piece_by_name(letter).cells, ROTATIONS[rotation_index])
    shift = np.min(np.asarray(rotated_cells), axis=0)  # rest_cells = rotated cells - shift
    found: list[TiltedPlace] = []
    for grasp in top_down_grasps(cells):
        for angle in (math.pi / 2, -math.pi / 2):
            turn = np.rint(_axis_rotation(grasp.axis, angle)).astype(np.int64)
            new_rotation = turn @ ROTATIONS[rotation_index]
            index = _rotation_index(new_rotation)
            if _down(new_rotation) not in stable:
                continue
            # Cell-frame points p (rest frame) map to turn @ (p + shift) in the new rotated frame; a unit cube
            # [c, c + 1] maps to a cube whose corner is min over its corners, so normalise with the new cells.
            new_raw = rotate(piece_by_name(letter).cells, new_rotation)
            new_shift = np.min(np.asarray(new_raw), axis=0)
            tcp_rot = turn @ (np.asarray(grasp.tcp) + shift)
            # rotate() maps cell indices; the cube [c, c+1] under `turn` occupies [turn c + min(turn 0..1)].
            offset = np.minimum(turn @ np.ones(3), 0.0)
            place_tcp = tcp_rot - (new_shift + offset)
            tool = turn.astype(float) @ grasp.tool_rotation()
            held = (np.asarray(cells, float) + 0.5 - np.asarray(grasp.tcp)) @ turn.T.astype(float) * CUBE
            placed = stand_set_down(held, tool, grasp.width + 2 * RELEASE_GAP, CUBE, layout.regrasp_stand)
            if placed is None:
                continue
            found.append(TiltedPlace(rotation_index, grasp, angle, index, tuple(place_tcp), tool, STAND_RELEASE,
                                     placed.tcp))
    return found


def _down(rotation: np.ndarray) -> RestClass:
    return tuple(int(v) for v in rotation.T @ np.array([0, 0, -1]))


@cache
def target_classes(letter: str, orientation: int) -> frozenset[RestClass]:
    """Rest classes whose rotations produce the given orientation (several for symmetric pieces)."""
    cells = piece_by_name(letter).cells
    shape = orientations(cells)[orientation]
    return frozenset(_down(r) for r in ROTATIONS if normalize(rotate(cells, r)) == shape)


@cache
def class_graph(letter: str) -> dict[RestClass, tuple[tuple[RestClass, int], ...]]:
    """Regrasp graph of a piece: stable class -> (reachable class, number of tilted places that reach it)."""
    graph: dict[RestClass, tuple[tuple[RestClass, int], ...]] = {}
    for key in stable_classes(letter):
        counts: dict[RestClass, int] = {}
        for place in tilted_places(letter, rest_classes(letter)[key][0]):
            new_key = _down(ROTATIONS[place.new_rotation])
            if new_key != key:
                counts[new_key] = counts.get(new_key, 0) + 1
        graph[key] = tuple(sorted(counts.items()))
    return graph


def regrasp_sequences(letter: str, start: RestClass, goals: frozenset[RestClass],
                      max_regrasps: int = 3) -> list[list[RestClass]]:
    """Shortest class sequences from `start` to any goal (start included), fewest regrasps first, then longer
    alternatives up to `max_regrasps`, so a planner can fall back when a shortest one fails in motion."""
    return [list(path) for path in _sequences(letter, start, frozenset(goals), max_regrasps)]


@cache
def _sequences(letter: str, start: RestClass, goals: frozenset[RestClass],
               max_regrasps: int) -> tuple[tuple[RestClass, ...], ...]:
    graph = class_graph(letter)
    if start not in graph:
        return ()
    found: list[tuple[RestClass, ...]] = []
    queue: deque[list[RestClass]] = deque([[start]])
    while queue:
        path = queue.popleft()
        if path[-1] in goals:
            found.append(tuple(path))
            continue
        if len(path) - 1 >= max_regrasps:
            continue
        for nxt, _ in graph[path[-1]]:
            if nxt not in path:
                queue.append(path + [nxt])
    return tuple(found)


def minimum_regrasps(letter: str, start: RestClass, orientation: int) -> int | None:
    """The graph's minimum number of regrasps from a rest class to a target orientation (None: unreachable)."""
    sequences = regrasp_sequences(letter, start, target_classes(letter, orientation))
    return None if not sequences else len(sequences[0]) - 1
