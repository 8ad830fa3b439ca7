"""Resting poses of a Soma piece on the table and the top-down parallel grasps available in each.

A piece is a set of unit cubes. Its rotation on the table is one of the 24 cube rotations; the 4 that differ
by a turn about the vertical share a *rest class* (which face points down). A class is stable when the centre
of mass (the mean of the cube centres) lies inside the support polygon of the bottom cubes by a margin.
Grasps close along the world x or y axis on the two outer faces of one row of cubes in one layer (pads centred
on the layer, or raised for the bottom layer to clear the fixture); every part of
the gripper (fingers, housing, camera) is an axis-aligned box for these 90-degree yaws, so clearance is exact
interval arithmetic, much faster than building fcl objects (the action mask asks thousands of times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.spatial import ConvexHull

from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import piece_by_name
from world_model.puzzle.rotations import ROTATIONS, normalize, rotate
from world_model.robot.posx import rot_x, rot_z
from world_model.robot.tooling import D435I, RG2

Cell = tuple[int, int, int]
CUBE = 0.025  # m; equals DEFAULT_LAYOUT.cube_size (tested)
STABILITY_MARGIN = 0.05  # cube units (1.25 mm): the centre of mass must be this far inside the support polygon
RELEASE_GAP = 0.010  # m per side: how far the fingers open beyond the piece to approach and release
CELL_SLACK = 0.0005  # m: cubes are shrunk by this so that exact face contact (the pads) is not a collision
TABLE_CLEARANCE = 0.001  # m: no gripper part may come closer to the table than this
# Bottom-layer grasps also come raised so the fingertips pass over the 10 mm fixture; the pads then still
# cover 14 of the cube's 25 mm.
RAISED_PAD_LIFT = DEFAULT_LAYOUT.fixture_height + TABLE_CLEARANCE - (CUBE - RG2.pad_length) / 2


@dataclass(frozen=True, slots=True)
class Grasp:
    """A top-down grasp of a piece lying in a known rest: closing axis (0 = x, 1 = y), gripper yaw (rad),
    TCP position in cube units in the frame of the rest's cells, and the width between the pads (m)."""

    axis: int
    yaw: float
    tcp: tuple[float, float, float]
    width: float

    def tool_rotation(self) -> np.ndarray:
        """World rotation of the TCP frame: z down, x (the closing axis) along world x or y."""
        return rot_z(self.yaw) @ rot_x(math.pi)


def tool_boxes(opening: float) -> np.ndarray:
    """Gripper parts as boxes (n, 2, 3: min and max corners) in the TCP frame with the fingers `opening` apart.

    The TCP frame is the flange frame moved 0.195 m along its z axis; the housing's long side lies along the
    closing axis (the RG2 is 149 mm wide along the finger motion and 36 mm deep).
    """
    t, w, length = RG2.finger_size
    tip = RG2.pad_length / 2.0
    along_closing, across = RG2.body_size[:2]
    tcp = RG2.flange_to_tcp
    half = opening / 2.0
    cam = np.asarray(D435I.mount_offset)
    cam_half = np.array([0.045, 0.0125, 0.0125])
    return np.array([
        [[-half - t, -w / 2, tip - length], [-half, w / 2, tip]],
        [[half, -w / 2, tip - length], [half + t, w / 2, tip]],
        [[-along_closing / 2, -across / 2, -tcp], [along_closing / 2, across / 2, RG2.body_size[2] - tcp]],
        [[cam[0] - cam_half[0], cam[1] - cam_half[1], cam[2] - tcp - cam_half[2]],
         [cam[0] + cam_half[0], cam[1] + cam_half[1], cam[2] - tcp + cam_half[2]]],
    ])


def world_boxes(boxes: np.ndarray, rotation: np.ndarray, position, sweep_up: bool = False) -> np.ndarray:
    """Axis-aligned world boxes of tool boxes under a rotation by multiples of 90 deg and a translation;
    `sweep_up` extends each box to z = +inf (the volume it passes through descending from above)."""
    corners_lo = boxes[:, 0] @ rotation.T
    corners_hi = boxes[:, 1] @ rotation.T
    out = np.stack([np.minimum(corners_lo, corners_hi), np.maximum(corners_lo, corners_hi)], axis=1)
    out = out + np.asarray(position, dtype=float)[None, None, :]
    if sweep_up:
        out[:, 1, 2] = np.inf
    return out


def cell_boxes(cells, origin=(0.0, 0.0, 0.0), slack: float = CELL_SLACK) -> np.ndarray:
    """Unit cubes (n, 2, 3) in metres at `origin` + cell * CUBE, shrunk by `slack` on every side."""
    c = np.asarray(list(cells), dtype=float).reshape(-1, 3) * CUBE + np.asarray(origin, dtype=float)
    return np.stack([c + slack, c + CUBE - slack], axis=1)


def boxes_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether any box of a overlaps any box of b (open intervals: touching faces do not count)."""
    if len(a) == 0 or len(b) == 0:
        return False
    lo = np.maximum(a[:, None, 0, :], b[None, :, 0, :])
    hi = np.minimum(a[:, None, 1, :], b[None, :, 1, :])
    return bool(np.any(np.all(lo < hi, axis=2)))


def down_axis(rotation: np.ndarray) -> tuple[int, int, int]:
    """The piece-frame direction that points down under a rotation: the key of its rest class."""
    return tuple(int(v) for v in rotation.T @ np.array([0, 0, -1]))


@cache
def rest_classes(letter: str) -> dict[tuple[int, int, int], tuple[int, ...]]:
    """Rest class (down axis in the piece frame) -> indices into ROTATIONS of its 4 rotations."""
    classes: dict[tuple[int, int, int], list[int]] = {}
    for index, rotation in enumerate(ROTATIONS):
        classes.setdefault(down_axis(rotation), []).append(index)
    return {key: tuple(v) for key, v in classes.items()}


def rest_cells(letter: str, rotation_index: int) -> tuple[Cell, ...]:
    """The piece's cells under a rotation, translated to sit on z = 0 with its bounding box at the origin."""
    return normalize(rotate(piece_by_name(letter).cells, ROTATIONS[rotation_index]))


def is_stable(cells) -> bool:
    """Whether cubes lying on the table with these cells stay put: centre of mass inside the support polygon."""
    arr = np.asarray(list(cells), dtype=float)
    bottom = arr[arr[:, 2] == arr[:, 2].min()]
    corners = np.array([(x + dx, y + dy) for x, y, _ in bottom for dx in (0, 1) for dy in (0, 1)])
    hull = ConvexHull(corners)
    com = arr[:, :2].mean(axis=0) + 0.5
    return bool(np.all(hull.equations[:, :2] @ com + hull.equations[:, 2] <= -STABILITY_MARGIN))


@cache
def stable_classes(letter: str) -> tuple[tuple[int, int, int], ...]:
    """The rest classes in which the piece lies stably on the table."""
    return tuple(key for key, rots in rest_classes(letter).items() if is_stable(rest_cells(letter, rots[0])))


def _grasp_clear(cells: tuple[Cell, ...], grasp: Grasp) -> bool:
    own = cell_boxes(cells)
    rotation = grasp.tool_rotation()
    position = np.asarray(grasp.tcp) * CUBE
    closed = world_boxes(tool_boxes(grasp.width), rotation, position)
    approach = world_boxes(tool_boxes(grasp.width + 2 * RELEASE_GAP), rotation, position, sweep_up=True)
    return (float(closed[:, 0, 2].min()) >= TABLE_CLEARANCE and not boxes_overlap(closed, own)
            and not boxes_overlap(approach, own))


@cache
def top_down_grasps(cells: tuple[Cell, ...]) -> tuple[Grasp, ...]:
    """Every top-down grasp of cubes lying with these cells: pads on the outer faces of a row in a layer,
    width within the stroke, approach, close and lift clear of the piece itself and of the table."""
    grasps: list[Grasp] = []
    max_width = RG2.stroke_max - 2 * RELEASE_GAP
    for axis in (0, 1):
        other = 1 - axis
        rows = sorted({(c[other], c[2]) for c in cells})
        for row, layer in rows:
            along = [c[axis] for c in cells if c[other] == row and c[2] == layer]
            a0, a1 = min(along), max(along) + 1
            width = (a1 - a0) * CUBE
            if width > max_width:
                continue
            for lift in ((0.0, RAISED_PAD_LIFT / CUBE) if layer == 0 else (0.0,)):
                tcp = [0.0, 0.0, layer + 0.5 + lift]
                tcp[axis] = (a0 + a1) / 2.0
                tcp[other] = row + 0.5
                for yaw in ((0.0, math.pi) if axis == 0 else (math.pi / 2, -math.pi / 2)):
                    grasp = Grasp(axis, yaw, (tcp[0], tcp[1], tcp[2]), width)
                    if _grasp_clear(cells, grasp):
                        grasps.append(grasp)
    return tuple(grasps)
