"""Righting a piece that rests tilted, as pure functions: a polycube can rest on a slanted face of its convex
hull (about 45 deg about one of its axes), where no grid rest describes it and no top-down grasp fits it.

Seen in trial seeds 50147 (T) and 50262 (B), both set down after a take-out, and 40177 (B flipped as if it were
V): the chooser could only plan the piece as doubted, which never goes next, so the build ended in a dead end.

Design: the piece is gripped across the axis it is tilted about (that axis lies level, so the faces it meets
stand vertical) with the tool turned about that closing axis by the tilt, so in the hand the piece sits as it
would on its grid; the set-down at a staging spot is top-down, which leaves it square on the table. The plan is
a take-out plan (take_out.py's steps and set_down_centres apply): the grip where the piece lies, the centres
it would have righted about the grip. Only runs that span the piece's whole extent along the closing axis
are gripped, so the tilted fingers pass outside every cube.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from skills.nodes.geometry import GraspRun, Transfer, resting_grid, top_down_pose
from skills.nodes.take_out import TakeOutPlan
from skills.perception.fusion import pose_from_centres
from skills.recovery import Remedy
from world_model.failures import Failure, FailureCategory
from world_model.puzzle.pieces import piece_by_name
from world_model.puzzle.rotations import normalize, orientations

TILTED_DEG = 15.0  # a rest this far off square is tilted; square rests measure 0-3 deg in the simulator
LEVEL_AXIS_DEG = 15.0  # a piece axis this close to the table plane can be the closing axis
MAX_TURN_DEG = 60.0  # the largest turn about the closing axis a righting takes
STABLE_MARGIN = 0.1  # cube widths the centre of mass keeps inside the righted rest's footprint
MAX_RIGHTINGS = 3  # per run: a turn and a righting, and one more try


def tilt_deg(letter: str, centres: np.ndarray, cube_size: float) -> float:
    """How far the piece's nearest-to-vertical axis is from vertical (deg): 0 for a square rest."""
    rotation = pose_from_centres(letter, centres, cube_size)[:3, :3]
    return float(np.degrees(np.arccos(min(1.0, float(np.max(np.abs(rotation[2])))))))


def tilted_letters(estimates: Mapping, letters) -> list[str]:
    """The letters among `letters` whose estimate rests tilted, in letter order."""
    return sorted(k for k in letters if k in estimates and len(estimates[k].cube_centres)
                  and tilt_deg(k, estimates[k].cube_centres, estimates[k].cube_size) > TILTED_DEG)


def _axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation by `angle` (rad) about the unit vector `axis`."""
    return Rotation.from_rotvec(np.asarray(axis, dtype=float) * angle).as_matrix()


def _turns(rotation: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """(level closing axis, turn about it in rad) that bring another piece axis vertical, smallest turn first."""
    found = []
    for j in range(3):
        if abs(rotation[2, j]) > math.sin(math.radians(LEVEL_AXIS_DEG)):
            continue
        h = np.array([rotation[0, j], rotation[1, j], 0.0])
        h /= np.linalg.norm(h)
        for k in range(3):
            if k == j:
                continue
            v = rotation[:, k] - (rotation[:, k] @ h) * h
            v /= np.linalg.norm(v)
            for target in (np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])):
                angle = math.atan2(float(h @ np.cross(v, target)), float(v @ target))
                if abs(angle) <= math.radians(MAX_TURN_DEG):
                    found.append((h, angle))
    unique: list[tuple[np.ndarray, float]] = []
    for h, angle in sorted(found, key=lambda t: abs(t[1])):
        if not any(abs(h @ h2) > 0.99 and abs(angle * (h @ h2) - a2) < 0.02 for h2, a2 in unique):
            unique.append((h, angle))
    return unique


def stable_rest(cells: tuple[tuple[int, int, int], ...]) -> bool:
    """Whether a piece resting on its grid with `cells` (z = 0 at the bottom) keeps its centre of mass inside the
    footprint of its bottom cubes by STABLE_MARGIN."""
    arr = np.asarray(cells, dtype=float)
    bottom = arr[arr[:, 2] == 0][:, :2]
    corners = np.vstack([bottom + d for d in ((-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5))])
    hull = ConvexHull(corners)
    com = np.append(arr[:, :2].mean(axis=0), 1.0)
    return bool(np.all(hull.equations @ com <= -STABLE_MARGIN))


def _level_columns(cells: np.ndarray, along: int) -> list[tuple[int, int, int, int]]:
    """(across, z, low, high) of every column of `cells` along grid axis `along` that spans the piece's whole
    extent along it: only there do fingers closing along it stand outside every cube, however the piece turns
    about that axis."""
    across = 1 - along
    low, high = int(cells[:, along].min()), int(cells[:, along].max())
    found = []
    for u, z in sorted({(int(c[across]), int(c[2])) for c in cells}):
        if {int(c[along]) for c in cells if c[across] == u and c[2] == z} == set(range(low, high + 1)):
            found.append((u, z, low, high))
    return found


def _torque_arm(centroid: np.ndarray, grip: np.ndarray, h: np.ndarray) -> float:
    """Horizontal distance across the closing axis `h` from the grip to the centre of mass (m): the piece hangs
    from the grip with this lever."""
    offset = (centroid - grip)[:2]
    return float(np.linalg.norm(offset - (offset @ h[:2]) * h[:2]))


def righting_plans(letter: str, centres: np.ndarray, cube_size: float, table_z: float) -> list[TakeOutPlan]:
    """Take-out plans that right the tilted piece `letter` with cube centres `centres` onto a stable square rest
    (the grip where it lies, the centres righted about the grip): the smallest turn first, then the grip nearest
    the centre of mass across the closing axis (the piece hangs from the grip with least torque). A turn onto an
    unstable rest is never planned: released, the piece tips back (seed 50262: B righted onto one cube fell back
    to 45 deg)."""
    centres = np.asarray(centres, dtype=float)
    rotation = pose_from_centres(letter, centres, cube_size)[:3, :3]
    centroid = centres.mean(axis=0)
    shapes = set(orientations(piece_by_name(letter).cells))
    ranked = []
    for h, angle in _turns(rotation):
        turn = _axis_angle(h, angle)
        righted = (centres - centroid) @ turn.T + centroid
        grid = resting_grid(righted, cube_size, table_z)
        if normalize(grid.cells) not in shapes or not stable_rest(grid.cells):
            continue
        cells = np.asarray(grid.cells)
        yaw = math.atan2(h[1], h[0])
        along = 0 if abs(math.cos(yaw - grid.yaw)) > abs(math.sin(yaw - grid.yaw)) else 1
        bottom = float(righted[:, 2].min()) - cube_size / 2
        for u, z, low, high in _level_columns(cells, along):
            centre = np.zeros(3)
            centre[along], centre[1 - along], centre[2] = (low + high) / 2, u, z
            grip_righted = grid.world(centre)
            grip = turn.T @ (grip_righted - centroid) + centroid
            pose = top_down_pose(grip, yaw)
            pose[:3, :3] = turn.T @ pose[:3, :3]
            run = GraspRun(centre, along, z, (high - low + 1) * cube_size)
            # Righted about the grip point, where take_out.set_down_centres takes the centres from.
            plan = TakeOutPlan(letter, Transfer(pose, pose, run.width, run), righted + (grip - grip_righted),
                               float(grip_righted[2]) - bottom)
            ranked.append(((round(abs(angle), 2), _torque_arm(centroid, grip, h)), plan))
    return [plan for _, plan in sorted(ranked, key=lambda t: t[0])]


def turning_plans(letter: str, centres: np.ndarray, cube_size: float) -> list[TakeOutPlan]:
    """Take-out plans that grip the tilted piece top-down across a level axis and set it down still tilted but
    turned half round about the vertical: when no righting's tilted pick is clear or reachable where the piece
    lies (seed 50262: the housing met T, then no IK), the righting tilts the tool the other way from the new
    rest. Grips nearest the centre of mass first."""
    centres = np.asarray(centres, dtype=float)
    rotation = pose_from_centres(letter, centres, cube_size)[:3, :3]
    centroid = centres.mean(axis=0)
    # The lowest corner of a cube turned by `rotation` lies this far below its centre.
    reach_down = cube_size / 2 * float(np.sum(np.abs(rotation[2])))
    lowest = float(centres[:, 2].min()) - reach_down
    ranked = []
    for h, _ in _turns(rotation)[:1]:
        yaw = math.atan2(h[1], h[0])
        level = np.array([[math.cos(yaw), math.sin(yaw), 0.0], [-math.sin(yaw), math.cos(yaw), 0.0], [0, 0, 1.0]])
        along_h = (centres - centroid) @ level.T  # x along h; y, z across it
        steps = np.rint(along_h[:, 0] / cube_size).astype(int)
        low, high = int(steps.min()), int(steps.max())
        columns = {tuple(int(j) for j in np.nonzero(np.linalg.norm(along_h[:, 1:] - a[1:], axis=1) < cube_size / 3)[0])
                   for a in along_h}
        for members in sorted(columns):
            if {int(steps[i]) for i in members} != set(range(low, high + 1)):
                continue
            grip = centres[list(members)].mean(axis=0)
            pose = top_down_pose(grip, yaw)
            run = GraspRun(np.zeros(3), 0, 0, (high - low + 1) * cube_size)
            plan = TakeOutPlan(letter, Transfer(pose, pose, run.width, run), centres, float(grip[2]) - lowest,
                               set_down_turn=math.pi)
            ranked.append((_torque_arm(centroid, grip, h), plan))
    return [plan for _, plan in sorted(ranked, key=lambda t: t[0])]


def wants_righting(failure: Failure, tilted: list[str], rightings_so_far: int) -> bool:
    """Whether to right a tilted piece: the chooser found no legal placement (a tilted piece is only ever planned
    as doubted, which never goes next) while one rests tilted, within MAX_RIGHTINGS."""
    return failure.category is FailureCategory.SEQUENCE and bool(tilted) and rightings_so_far < MAX_RIGHTINGS


def rightings_so_far(remedies) -> int:
    """How many times this run chose to right a tilted piece (from world.failures.remedies)."""
    return sum(1 for _, _, remedy in remedies if remedy == Remedy.RIGHT.value)
