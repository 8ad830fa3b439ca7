"""Clearing the regrasp stand, as pure functions: when the piece on the stand cannot go next and no other
first step works without the stand (the stand dead end, trial seed 5012), the piece goes back to the table.

Design: the piece is gripped top-down where it rests on the stand (its own best grasp run, nothing around it
on the stand) and set down in the same orientation on a free staging spot with take_out.py's steps, so the
normal cycle then plans it from the table like any other piece (a flip later if it needs one).
"""

from __future__ import annotations

import numpy as np

from skills.nodes.geometry import RestingGrid, Transfer, grasp_runs, top_down_pose
from skills.nodes.take_out import TakeOutPlan
from skills.recovery import Remedy
from world_model.failures import Failure, FailureCategory

MAX_STAND_CLEARS = 2  # per run: a stand piece set back on the table twice and still a dead end is not the stand


def wants_stand_cleared(failure: Failure, stand_letter: str | None, clears_so_far: int) -> bool:
    """Whether a failure is the stand dead end: no legal placement while a piece sits on the stand (the chooser
    already tried letting it wait for a direct first step of another piece), within MAX_STAND_CLEARS."""
    return (failure.category is FailureCategory.SEQUENCE and stand_letter is not None
            and clears_so_far < MAX_STAND_CLEARS)


def stand_clear_plan(letter: str, grid: RestingGrid) -> TakeOutPlan | None:
    """The grasp that lifts `letter` off the stand as it rests there (`grid`), as a take-out plan whose grasp
    is where the piece sits (so take_out_steps and set_down_centres apply), or None when no run can be gripped."""
    runs = grasp_runs(grid.cells, grid.cube_size)
    if not runs:
        return None
    run = runs[0]
    yaw = grid.yaw + (np.pi / 2 if run.axis == 1 else 0.0)
    grip = top_down_pose(grid.world(run.centre) + [0.0, 0.0, run.lift], yaw)
    centres = np.array([grid.world(np.array(c, dtype=float)) for c in grid.cells])
    bottom = float(np.min(centres[:, 2])) - grid.cube_size / 2
    return TakeOutPlan(letter, Transfer(grip, grip, run.width, run), centres, float(grip[2, 3]) - bottom)


def stand_clears_so_far(remedies) -> int:
    """How many times this run chose to clear the stand (from world.failures.remedies)."""
    return sum(1 for _, _, remedy in remedies if remedy == Remedy.CLEAR_STAND.value)
