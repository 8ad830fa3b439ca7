"""Flips on the regrasp stand as pure geometry on a resting piece's integer cells: pick top-down, turn the
tool by +-90 deg about the closing axis, set the piece down on the stand; it then rests on another face.

A placement is reachable when a chain of at most two flips takes the piece from its current rest to one a
top-down transfer reaches the placement from (`transfer_chains`). Everything is keyed on integer cells and
cached, so the choosers' masks and the executing skill use the same reachability.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from skills.motion.stand import stand_set_down
from skills.nodes.geometry import GraspRun, RestingGrid, _matching_runs, grasp_runs, top_down_pose
from world_model.cell_layout import CellLayout, Stand
from world_model.puzzle.rotations import normalize

Cell = tuple[int, int, int]
MAX_FLIPS = 2
FLIP_RELEASE_GAP = 0.012  # m each side the fingers open beyond the piece at release (MotionSettings.finger_clearance)
CLOSING_FLIP = np.diag([-1.0, -1.0, 1.0])  # the other closing direction: tool x and y reversed


def _quarter_turn_about(axis: int, sign: int) -> np.ndarray:
    """Integer rotation by sign * 90 deg about the x (0) or y (1) axis."""
    c, s = 0, sign
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@dataclass(frozen=True)
class StandFlip:
    """One flip of a piece resting with `from_cells`: the top-down grasp `run`, the quarter turn `sign` about its
    closing axis, the closing direction (`reversed_closing`: tool x against the grid axis), the rest cells on the
    stand afterwards (normalised), and the set-down in the stand frame at yaw 0: TCP position, tool rotation, and
    the cube centres in the order of `from_cells`."""

    from_cells: tuple[Cell, ...]
    run: GraspRun
    sign: int
    reversed_closing: bool
    cells: tuple[Cell, ...]
    tcp: np.ndarray
    tool: np.ndarray
    centres: np.ndarray

    @property
    def turn(self) -> np.ndarray:
        """The piece's rotation in its grid frame (integer matrix)."""
        return _quarter_turn_about(self.run.axis, self.sign)


def pick_rotation(axis: int, reversed_closing: bool) -> np.ndarray:
    """Top-down tool rotation in a grid frame for a run along `axis`."""
    tool = top_down_pose(np.zeros(3), 0.0 if axis == 0 else math.pi / 2)[:3, :3]
    return tool @ CLOSING_FLIP if reversed_closing else tool


@lru_cache(maxsize=20_000)
def stand_flips(cells: tuple[Cell, ...], cube: float, stand: Stand) -> tuple[StandFlip, ...]:
    """Every executable flip of a piece resting with `cells` (integer centres, z = 0 at the bottom): each
    top-down grasp run with finger room, both quarter turns, both closing directions, whose set-down on the
    stand is stable and clear of the gripper."""
    arr = np.asarray(cells, dtype=float)
    found = []
    for run in grasp_runs(cells, cube):
        if run.lift:
            continue
        for sign in (1, -1):
            turn = _quarter_turn_about(run.axis, sign)
            rel = (arr - run.centre) @ turn.T * cube
            new_cells = normalize(np.rint(arr @ turn.T).astype(int))
            for reversed_closing in (False, True):
                tool = turn @ pick_rotation(run.axis, reversed_closing)
                placed = stand_set_down(rel, tool, run.width + 2 * FLIP_RELEASE_GAP, cube, stand)
                if placed is not None:
                    found.append(StandFlip(cells, run, sign, reversed_closing, new_cells, placed.tcp, tool,
                                           placed.cube_centres))
    return tuple(found)


def _stand_grid(cells: tuple[Cell, ...], cube: float) -> RestingGrid:
    return RestingGrid(0.0, np.zeros(3), cells, cube)


@lru_cache(maxsize=200_000)
def _chains(cells: tuple[Cell, ...], target: tuple[Cell, ...], occupied: frozenset[Cell], layout: CellLayout,
            max_flips: int) -> tuple[tuple[StandFlip, ...], ...]:
    cube = layout.cube_size

    def direct(rest: tuple[Cell, ...]) -> bool:
        found = _matching_runs(_stand_grid(rest, cube), target, occupied, layout)
        return bool(found and found[2])

    if direct(cells):
        return ((),)
    chains: list[tuple[StandFlip, ...]] = []
    if max_flips < 1:
        return ()
    firsts = stand_flips(cells, cube, layout.regrasp_stand)
    ends: dict[tuple[Cell, ...], bool] = {}
    for f1 in firsts:
        if f1.cells not in ends:
            ends[f1.cells] = direct(f1.cells)
        if ends[f1.cells]:
            chains.append((f1,))
    if max_flips >= 2:
        for f1 in firsts:
            if ends[f1.cells]:
                continue
            for f2 in stand_flips(f1.cells, cube, layout.regrasp_stand):
                if f2.cells not in ends:
                    ends[f2.cells] = direct(f2.cells)
                if ends[f2.cells]:
                    chains.append((f1, f2))
                    break
    return tuple(chains)


def transfer_chains(cells, target_cells, occupied: frozenset[Cell], layout: CellLayout,
                    max_flips: int = MAX_FLIPS) -> tuple[tuple[StandFlip, ...], ...]:
    """Flip chains (fewest flips first; () is the direct transfer) after which a top-down transfer moves the
    piece resting with `cells` onto `target_cells`; empty when none within `max_flips`."""
    rest = tuple(tuple(int(v) for v in c) for c in cells)
    target = tuple(sorted(tuple(int(v) for v in c) for c in target_cells))
    return _chains(rest, target, frozenset(occupied), layout, max_flips)


def reachable_rests(cells: tuple[Cell, ...], layout: CellLayout, max_flips: int = MAX_FLIPS) -> frozenset[tuple[Cell, ...]]:
    """Rest cells (normalised) a piece resting with `cells` can reach with at most `max_flips` flips."""
    return _reachable(tuple(tuple(int(v) for v in c) for c in cells), layout, max_flips)


@lru_cache(maxsize=20_000)
def _reachable(cells: tuple[Cell, ...], layout: CellLayout, max_flips: int) -> frozenset[tuple[Cell, ...]]:
    found = {normalize(cells)}
    frontier = [cells]
    for _ in range(max_flips):
        nxt = []
        for rest in frontier:
            for flip in stand_flips(rest, layout.cube_size, layout.regrasp_stand):
                if flip.cells not in found:
                    found.add(flip.cells)
                    nxt.append(flip.cells)
        frontier = nxt
    return frozenset(found)


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def flip_pick_tcp(grid: RestingGrid, flip: StandFlip) -> np.ndarray:
    """World TCP pose of the flip's top-down pick of the resting piece."""
    pose = np.eye(4)
    pose[:3, :3] = _rot_z(grid.yaw) @ pick_rotation(flip.run.axis, flip.reversed_closing)
    pose[:3, 3] = grid.world(flip.run.centre)
    return pose


def flip_set_down_tcp(flip: StandFlip, stand: Stand, table_z: float, stand_yaw: float) -> np.ndarray:
    """World TCP pose of the flip's set-down with the stand frame turned by `stand_yaw` (a multiple of 90 deg)."""
    yaw = _rot_z(stand_yaw)
    pose = np.eye(4)
    pose[:3, :3] = yaw @ flip.tool
    pose[:3, 3] = np.array([stand.center[0], stand.center[1], stand.top_z(table_z)]) + yaw @ flip.tcp
    return pose


def on_stand(grid: RestingGrid, layout: CellLayout, table_z: float) -> bool:
    """Whether a resting piece lies on the stand (its bottom is nearer the stand's top than the table)."""
    bottom = float(grid.origin[2]) - grid.cube_size / 2
    return bottom > table_z + layout.regrasp_stand.height / 2
