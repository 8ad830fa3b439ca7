"""Setting a piece down on the regrasp stand with the tool horizontal (a flip): where the TCP must be so that
the piece rests on the stand's top with its centre of mass over the support, while every gripper part that
hangs below the top (housing, fingers, camera, the flange and link_6) stays beside the stand.

Pure interval arithmetic on axis-aligned boxes: a flip turns the tool by multiples of 90 deg, so every
gripper box stays axis-aligned. Frames: the stand frame has world axes and its origin at the centre of the
stand's top face. The arm beyond link_6 (link_5 and up) is left to the collision scene's exact check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from skills.motion.grasps import tool_boxes, world_boxes
from world_model.cell_layout import Stand
from world_model.robot.tooling import RG2

SUPPORT_MARGIN = 0.005  # m the centre of mass must lie inside the supported footprint (a 2 mm drop must not tip it)
STAND_CLEARANCE = 0.002  # m every gripper box keeps from the stand's faces
TABLE_CLEARANCE = 0.005  # m every gripper box keeps above the table
SEARCH_STEP = 0.0025  # m grid of piece positions on the stand tried around the centred one
SEARCH_RADIUS = 0.030  # m farthest the centre of mass is moved off the stand's centre
# link_6 as a box in the TCP frame: its 45 mm radius cylinder spans the 50 mm behind the flange face.
WRIST_BOX = np.array([[-0.045, -0.045, -RG2.flange_to_tcp - 0.050], [0.045, 0.045, -RG2.flange_to_tcp]])


@dataclass(frozen=True)
class StandSetDown:
    """Where a flipped piece goes on the stand: the TCP position and the cube centres, both in the stand frame (m)."""

    tcp: np.ndarray
    cube_centres: np.ndarray


def gripper_boxes(opening: float) -> np.ndarray:
    """Fingers, housing, camera and link_6 as boxes (n, 2, 3) in the TCP frame, fingers `opening` apart."""
    return np.concatenate([tool_boxes(opening), WRIST_BOX[None]], axis=0)


def _supported(bottom_xy: np.ndarray, com_xy: np.ndarray, half_top: np.ndarray, cube: float) -> bool:
    """Whether the centre of mass lies SUPPORT_MARGIN inside the support polygon: the convex hull of the bottom
    cubes' squares clipped to the stand's top."""
    lo = np.maximum(bottom_xy - cube / 2, -half_top)
    hi = np.minimum(bottom_xy + cube / 2, half_top)
    inside = np.all(hi - lo > 1e-6, axis=1)
    if not np.any(inside):
        return False
    lo, hi = lo[inside], hi[inside]
    if np.all(np.abs(lo - lo[0]) < 1e-9) or len(lo) == 1:
        return bool(np.all(com_xy >= lo[0] + SUPPORT_MARGIN) and np.all(com_xy <= hi[0] - SUPPORT_MARGIN))
    corners = np.array([(x, y) for a in range(len(lo)) for x in (lo[a][0], hi[a][0]) for y in (lo[a][1], hi[a][1])])
    try:
        hull = ConvexHull(corners)
    except QhullError:
        return False
    return bool(np.all(hull.equations[:, :2] @ com_xy + hull.equations[:, 2] <= -SUPPORT_MARGIN))


def stand_set_down(centres_in_tcp: np.ndarray, tool_rotation: np.ndarray, opening: float, cube: float,
                   stand: Stand) -> StandSetDown | None:
    """The set-down of a held piece on the stand, or None when none is stable and clear.

    `centres_in_tcp`: the piece's cube centres relative to the TCP along world axes (m), `tool_rotation`: the
    TCP frame's world rotation (multiples of 90 deg), `opening`: the finger gap after release (m). The piece's
    lowest cubes rest on the top; its position in the plane is the centred one or the nearest one (2.5 mm grid,
    up to 30 mm off) where the centre of mass is supported and no gripper box reaches into the stand.
    """
    rel = np.asarray(centres_in_tcp, dtype=float)
    rotation = np.rint(np.asarray(tool_rotation, dtype=float))
    z_tcp = cube / 2 - float(rel[:, 2].min())
    bottom = rel[np.abs(rel[:, 2] - rel[:, 2].min()) < 1e-6][:, :2]
    com = rel[:, :2].mean(axis=0)
    half_top = np.asarray(stand.size, dtype=float) / 2
    stand_box = np.array([[-half_top[0] - STAND_CLEARANCE, -half_top[1] - STAND_CLEARANCE, -stand.height],
                          [half_top[0] + STAND_CLEARANCE, half_top[1] + STAND_CLEARANCE, STAND_CLEARANCE]])[None]
    local = world_boxes(gripper_boxes(opening), rotation, np.zeros(3))
    if float(local[:, 0, 2].min()) + z_tcp < -stand.height + TABLE_CLEARANCE:
        return None
    offsets = _OFFSETS  # where the centre of mass lands, nearest the stand's centre first
    tcp_xy = offsets - com
    # Gripper boxes against the stand for every offset at once (open intervals: touching is clear).
    lo = local[None, :, 0, :2] + tcp_xy[:, None, :]
    hi = local[None, :, 1, :2] + tcp_xy[:, None, :]
    below_top = local[:, 0, 2] + z_tcp < stand_box[0, 1, 2]
    hits = (np.all(lo < stand_box[0, 1, :2], axis=2) & np.all(hi > stand_box[0, 0, :2], axis=2)) & below_top[None]
    clear = ~np.any(hits, axis=1)
    # A necessary condition for support, for every offset at once: the centre of mass inside the bounding box
    # of the supported squares, shrunk by the margin.
    blo = np.maximum(bottom[None] + tcp_xy[:, None] - cube / 2, -half_top)
    bhi = np.minimum(bottom[None] + tcp_xy[:, None] + cube / 2, half_top)
    real = np.all(bhi - blo > 1e-6, axis=2)
    box_lo = np.where(real[..., None], blo, np.inf).min(axis=1)
    box_hi = np.where(real[..., None], bhi, -np.inf).max(axis=1)
    maybe = np.all(offsets >= box_lo + SUPPORT_MARGIN, axis=1) & np.all(offsets <= box_hi - SUPPORT_MARGIN, axis=1)
    for index in np.nonzero(clear & maybe)[0]:
        d = offsets[index]
        if not _supported(bottom + tcp_xy[index], d, half_top, cube):
            continue
        shift = np.array([tcp_xy[index][0], tcp_xy[index][1], z_tcp])
        return StandSetDown(shift, rel + shift)
    return None


def _search_offsets() -> np.ndarray:
    steps = np.arange(-SEARCH_RADIUS, SEARCH_RADIUS + 1e-9, SEARCH_STEP)
    offsets = np.array([(x, y) for x in steps for y in steps])
    return offsets[np.argsort(np.linalg.norm(offsets, axis=1), kind="stable")]


_OFFSETS = _search_offsets()
