"""Clearing the regrasp stand, as pure functions: when the piece on the stand cannot go next and no other
first step works without the stand (the stand dead end, trial seed 5012), the piece goes back to the table.
The same steps clear the assembly's footprint: a piece that slipped or was knocked into it and is seen lying there
(not placed) blocks transfers into the cells around it (trial seed 7010: L slipped there and six planning
collisions "held touches piece:L" followed), so after a planning, sequence or motion failure it is set down on
the staging area first.

Design: the piece is gripped top-down where it rests on the stand (its own best grasp run, nothing around it
on the stand) and set down in the same orientation on a free staging spot with take_out.py's steps, so the
normal cycle then plans it from the table like any other piece (a flip later if it needs one).
The same steps relocate a piece that no motion can be planned for where it lies (every flip onto the stand
singular or out of reach, trial seed 30190: seven "no executable flip of P"): set down elsewhere, it has other
joint solutions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from skills.nodes.geometry import RestingGrid, Transfer, grasp_runs, top_down_pose
from skills.nodes.take_out import TakeOutPlan
from skills.recovery import Remedy
from world_model.failures import Failure, FailureCategory

MAX_STAND_CLEARS = 2  # per run: a stand piece set back on the table twice and still a dead end is not the stand
MAX_FOOTPRINT_CLEARS = 3  # per run: pieces lifted out of the assembly's footprint (each a pick and a set-down)
MAX_RELOCATIONS = 2  # per run: pieces moved to another staging spot because nothing could be planned where they lay


def wants_stand_cleared(failure: Failure, stand_letter: str | None, clears_so_far: int) -> bool:
    """Whether a failure is the stand dead end: no legal placement while a piece sits on the stand (the chooser
    already tried letting it wait for a direct first step of another piece), within MAX_STAND_CLEARS."""
    return (failure.category is FailureCategory.SEQUENCE and stand_letter is not None
            and clears_so_far < MAX_STAND_CLEARS)


def wants_footprint_cleared(failure: Failure, in_footprint: Sequence[str], clears_so_far: int) -> bool:
    """Whether to lift the pieces lying in the assembly's footprint out before anything else: a planning or
    sequence failure, or a motion that failed (an arm blocked by what lies there), within MAX_FOOTPRINT_CLEARS."""
    blocking = failure.category in (FailureCategory.PLANNING, FailureCategory.SEQUENCE) or (
        failure.category is FailureCategory.EXECUTION and failure.kind != "stop")
    return blocking and bool(in_footprint) and clears_so_far < MAX_FOOTPRINT_CLEARS


def pieces_in_footprint(grids: Mapping[str, RestingGrid], placed: Sequence[str],
                        area: tuple[tuple[float, float], tuple[float, float]]) -> list[str]:
    """The pieces not placed whose believed rest (`grids`, the chooser's table grids) has a cube centre over the
    assembly's footprint `area` ((low xy, high xy)), in letter order."""
    (lx, ly), (hx, hy) = area
    out = []
    for letter, grid in sorted(grids.items()):
        if letter in placed:
            continue
        centres = np.array([grid.world(np.array(c, dtype=float)) for c in grid.cells])
        if np.any((centres[:, 0] >= lx) & (centres[:, 0] <= hx) & (centres[:, 1] >= ly) & (centres[:, 1] <= hy)):
            out.append(letter)
    return out


def stand_clear_plans(letter: str, grid: RestingGrid) -> list[TakeOutPlan]:
    """The grasps that lift `letter` where it rests (`grid`: on the stand, or on the table for a relocation),
    one per grippable run, as take-out plans whose grasp is where the piece sits (so take_out_steps and
    set_down_centres apply); empty when no run can be gripped."""
    centres = np.array([grid.world(np.array(c, dtype=float)) for c in grid.cells])
    bottom = float(np.min(centres[:, 2])) - grid.cube_size / 2
    plans = []
    for run in grasp_runs(grid.cells, grid.cube_size):
        yaw = grid.yaw + (np.pi / 2 if run.axis == 1 else 0.0)
        grip = top_down_pose(grid.world(run.centre) + [0.0, 0.0, run.lift], yaw)
        plans.append(TakeOutPlan(letter, Transfer(grip, grip, run.width, run), centres, float(grip[2, 3]) - bottom))
    return plans


def stand_clears_so_far(remedies) -> int:
    """How many times this run chose to clear the stand (from world.failures.remedies)."""
    return sum(1 for _, _, remedy in remedies if remedy == Remedy.CLEAR_STAND.value)


def footprint_clears_so_far(remedies) -> int:
    """How many times this run chose to clear the assembly's footprint (from world.failures.remedies)."""
    return sum(1 for _, _, remedy in remedies if remedy == Remedy.CLEAR_FOOTPRINT.value)


def wants_relocation(failure: Failure, history: Sequence[Failure], on_table: Sequence[str],
                     relocations_so_far: int) -> bool:
    """Whether to move the failing piece to another staging spot: a planning failure (no IK, singular,
    collision) of a piece lying on the table, the second such failure of that piece in a row of the run's
    history, within MAX_RELOCATIONS. Choosing another placement first is cheaper; repeated, the rest is the cause."""
    if failure.category is not FailureCategory.PLANNING or failure.piece not in on_table:
        return False
    if relocations_so_far >= MAX_RELOCATIONS:
        return False
    same = [f for f in history if f.piece == failure.piece]
    return bool(same) and same[-1].category is FailureCategory.PLANNING


def relocations_so_far(remedies) -> int:
    """How many times this run chose to relocate a piece (from world.failures.remedies)."""
    return sum(1 for _, _, remedy in remedies if remedy == Remedy.RELOCATE.value)
