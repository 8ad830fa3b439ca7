"""Taking a misplaced piece back out of the assembly, as pure functions: the grasp that holds it where it sits
(the insertion's grasp, with the fingers' room checked against the pieces that stay), the steps that lift it
out and set it down on a free spot of the staging area, and where its cubes then are (dead reckoning).

Design: the take-out reuses the insertion geometry backwards (a placement's grasp is exactly where the piece
is held in the assembly), so it needs no new grasp model; the piece then goes through the normal cycle
(look, choose, plan, place) from the staging area, which re-plans it with everything the cycle checks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from skills.nodes.geometry import RestingGrid, Transfer, assembly_point, plan_transfers, top_down_pose
from skills.nodes.steps import Step, at_height, yaw_of
from world_model.cell_layout import CellLayout
from world_model.robot.tooling import RG2
from world_model.state import AssemblySection

Cell = tuple[int, int, int]


@dataclass(frozen=True)
class TakeOutPlan:
    """How one placed piece comes out: its letter, the grasp in the assembly, its cube centres there (m), the
    grasp's height above the piece's lowest cube bottom (m) and a turn about the vertical at the set-down (rad)."""

    letter: str
    transfer: Transfer
    centres: np.ndarray
    grasp_height: float
    set_down_turn: float = 0.0


def _own_grid(cells: tuple[Cell, ...], cube_size: float) -> RestingGrid:
    low = np.min(np.array(cells, dtype=int), axis=0)
    shifted = tuple(tuple(int(v) for v in np.array(c) - low) for c in cells)
    return RestingGrid(0.0, np.zeros(3), shifted, cube_size)


def take_out_plan(layout: CellLayout, assembly: AssemblySection, letter: str,
                  table_z: float | None = None) -> TakeOutPlan | None:
    """The grasp that lifts placed piece `letter` straight out, with the fingers clear of every other placed
    piece (the ones resting on it must be out already), or None when no grasp leaves them room."""
    placed = next((p for p in assembly.placed if p.letter == letter), None)
    if placed is None:
        return None
    others = frozenset(c for p in assembly.placed if p.letter != letter for c in p.cells)
    transfers = plan_transfers(_own_grid(placed.cells, layout.cube_size), placed.cells, others, layout,
                               table_z=layout.table_height if table_z is None else table_z)
    if not transfers:
        return None
    centres = np.array([assembly_point(layout, c, table_z) for c in placed.cells])
    bottom = float(np.min(centres[:, 2])) - layout.cube_size / 2
    best = transfers[0]
    return TakeOutPlan(letter, best, centres, float(best.place_tcp[2, 3]) - bottom)


def take_out_order(layout: CellLayout, assembly: AssemblySection, letter: str,
                   table_z: float | None = None) -> tuple[str, ...]:
    """The pieces to lift out, in order, to free `letter` and then `letter` itself: the later placements in
    reverse order until nothing rests on `letter` and the fingers have room to grip it. Undoing the build
    backwards always works (each piece then has the neighbours it had when it went in, and its insertion grasp
    had room); stopping as soon as `letter` is free moves no more pieces than that needs. Empty when `letter`
    is not placed."""
    if letter not in assembly.placed_letters:
        return ()
    trial = AssemblySection(assembly.figure_name, assembly.figure_cells, list(assembly.placed))
    later = list(trial.placed_letters[trial.placed_letters.index(letter) + 1:])
    order: list[str] = []
    while trial.resting_on(letter) or take_out_plan(layout, trial, letter, table_z) is None:
        if not later:
            break
        order.append(later.pop())
        trial.remove(order[-1])
    return (*order, letter)


def take_out_all_order(layout: CellLayout, assembly: AssemblySection, letters: Sequence[str],
                       table_z: float | None = None) -> tuple[str, ...]:
    """The pieces to lift out, in order, to take every piece of `letters` out (in the order given, each with
    `take_out_order` on what is left after the ones before): a Verify that finds several pieces off their cells
    (seed 6000: T's insertion pushed P, L and Z out of place) gets all of them out, not only the worst, so no
    piece known to be off stays booked as placed."""
    trial = AssemblySection(assembly.figure_name, assembly.figure_cells, list(assembly.placed))
    order: list[str] = []
    for letter in letters:
        for k in take_out_order(layout, trial, letter, table_z):
            order.append(k)
            trial.remove(k)
    return tuple(order)


def set_down_centres(plan: TakeOutPlan, spot_xy: tuple[float, float], table_z: float) -> np.ndarray:
    """Where the piece's cubes are after it is set down with its grasp point above `spot_xy` on the table at
    `table_z` (the orientation it has in the plan, turned by the plan's set-down turn about the grasp point)."""
    grasp = plan.transfer.place_tcp[:3, 3]
    c, s = np.cos(plan.set_down_turn), np.sin(plan.set_down_turn)
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    down = np.array([spot_xy[0], spot_xy[1], table_z + plan.grasp_height])
    return (plan.centres - grasp) @ turn.T + down


def take_out_steps(plan: TakeOutPlan, spot_xy: tuple[float, float], table_z: float, motion,
                   closing_flip: bool = False) -> list[Step]:
    """Open, go above the piece, descend, grip, lift it out, carry it to `spot_xy`, set it down, release and
    retract. `closing_flip` turns the grasp by 180 deg about the tool axis (the same grasp, the other way)."""
    flip = np.diag([-1.0, -1.0, 1.0, 1.0]) if closing_flip else np.eye(4)
    grip = plan.transfer.place_tcp @ flip
    width = plan.transfer.width
    open_width = min(width + 2 * motion.finger_clearance, RG2.stroke_max)
    high = table_z + motion.transport_height
    down = top_down_pose(np.array([spot_xy[0], spot_xy[1], table_z + plan.grasp_height + motion.release_clearance]),
                         yaw_of(grip) + plan.set_down_turn)
    return [
        Step("open", "open", width=open_width),
        Step("above_piece", "joint", tcp=at_height(grip, high), any_closing_direction=False),
        Step("descend", "line", tcp=grip),
        Step("grasp", "grip", width=max(width - motion.grip_squeeze, 0.0), force=motion.grip_force),
        Step("settle", "dwell", seconds=motion.grip_settle, held=True),
        Step("lift_out", "line", tcp=at_height(grip, high), held=True),
        Step("to_set_down", "joint", tcp=at_height(down, high), held=True, any_closing_direction=False),
        Step("set_down", "line", tcp=down, speed=motion.slow_line_speed, held=True),
        Step("release", "open", width=open_width),
        Step("retract", "line", tcp=at_height(down, high)),
    ]


# Verify's wording (skills/nodes/perceive.py) for a piece with nothing of it left at its cells; one place, so a
# change of wording fails tests/skills/test_recovery.py.
ABSENT_PHRASES = ("is not seen in the assembly", "nothing of it is left")


def absent_from_cells(message: str) -> bool:
    """Whether Verify's report says nothing of the piece is at its planned cells (a grip there would close on
    nothing or on a neighbour, so the piece is un-placed as not seen and the next look searches for it)."""
    return any(phrase in message for phrase in ABSENT_PHRASES)
