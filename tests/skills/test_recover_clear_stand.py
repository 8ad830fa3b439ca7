"""The stand dead end: when to set the piece on the regrasp stand back on the table, the grasp that lifts it off
the stand, and where its cubes are after the set-down."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.cell import MotionSettings
from skills.nodes.choose import stand_piece, table_grids
from skills.nodes.clear_stand import (
    MAX_FOOTPRINT_CLEARS,
    MAX_RELOCATIONS,
    MAX_STAND_CLEARS,
    footprint_clears_so_far,
    pieces_in_footprint,
    relocations_so_far,
    stand_clear_plans,
    stand_clears_so_far,
    wants_footprint_cleared,
    wants_relocation,
    wants_stand_cleared,
)
from skills.nodes.geometry import RestingGrid
from skills.nodes.observers import assembly_area
from skills.nodes.take_out import set_down_centres, take_out_steps
from skills.recovery import Remedy
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.failures import Failure, FailureCategory
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.rotations import normalize
from world_model.state import AssemblySection, PieceEstimate, PieceLocation, PiecesSection, set_down

CUBE = 0.025
STAND_TOP = DEFAULT_LAYOUT.table_height + DEFAULT_LAYOUT.regrasp_stand.height


def on_stand_grid(letter: str, yaw: float = 0.3) -> RestingGrid:
    """`letter` resting flat on the stand's top, its first cube over the stand's centre."""
    cx, cy = DEFAULT_LAYOUT.regrasp_stand.center
    return RestingGrid(yaw, np.array([cx, cy, STAND_TOP + CUBE / 2]), normalize(piece_by_name(letter).cells), CUBE)


def sequence_failure(piece: str | None = None) -> Failure:
    return Failure(1.0, FailureCategory.SEQUENCE, "no_legal_placement", "root/choose", "no build order", piece)


def test_only_a_sequence_dead_end_with_a_piece_on_the_stand_clears_it_and_only_twice_per_run():
    assert wants_stand_cleared(sequence_failure(), "T", 0)
    assert wants_stand_cleared(sequence_failure(), "T", MAX_STAND_CLEARS - 1)
    assert not wants_stand_cleared(sequence_failure(), "T", MAX_STAND_CLEARS)
    assert not wants_stand_cleared(sequence_failure(), None, 0)
    planning = Failure(1.0, FailureCategory.PLANNING, "no_ik", "root/grasp", "no ik", "T")
    misplaced = Failure(1.0, FailureCategory.PLACEMENT, "misaligned", "root/verify", "off", "T")
    assert not wants_stand_cleared(planning, "T", 0) and not wants_stand_cleared(misplaced, "T", 0)
    remedies = [(1.0, "sequence/no_legal_placement", Remedy.CLEAR_STAND.value),
                (2.0, "placement/misaligned", Remedy.TAKE_OUT.value),
                (3.0, "sequence/no_legal_placement", Remedy.CLEAR_STAND.value)]
    assert stand_clears_so_far(remedies) == 2 and stand_clears_so_far([]) == 0


def test_the_chooser_sees_a_piece_estimated_on_the_stand_as_the_stand_piece():
    pieces, assembly = PiecesSection(), AssemblySection("cube", ())
    grid = on_stand_grid("T")
    centres = np.array([grid.world(np.array(c, dtype=float)) for c in grid.cells])
    pieces.estimates["T"] = PieceEstimate("T", centres, np.eye(6) * 1e-6, 0.0, PieceLocation.ON_STAND, CUBE)
    grids = table_grids(pieces, assembly, DEFAULT_LAYOUT.table_height)
    assert stand_piece(grids, DEFAULT_LAYOUT, DEFAULT_LAYOUT.table_height) == "T"


@given(st.sampled_from(PIECE_LETTERS), st.floats(-np.pi, np.pi))
def test_the_stand_piece_is_gripped_where_it_rests_and_set_down_flat_on_the_table(letter, yaw):
    grid = on_stand_grid(letter, yaw)
    plans = stand_clear_plans(letter, grid)
    assert plans, f"no grasp lifts {letter} off the stand"
    assert len({tuple(np.round(p.transfer.place_tcp[:3].ravel(), 6)) for p in plans}) == len(plans)  # one per run
    plan = plans[0]
    centres = np.array([grid.world(np.array(c, dtype=float)) for c in grid.cells])
    assert np.allclose(plan.centres, centres)
    grip = plan.transfer.place_tcp
    assert np.allclose(grip[:3, 2], [0.0, 0.0, -1.0])  # top-down
    assert centres[:, 2].min() - CUBE / 2 < grip[2, 3] < centres[:, 2].max() + CUBE / 2 + 0.01
    # The fingers close on the piece: the grip lies within the piece's footprint.
    assert np.min(np.linalg.norm(centres[:, :2] - grip[:2, 3], axis=1)) <= CUBE * 0.75
    table_z = DEFAULT_LAYOUT.table_height
    spot = DEFAULT_LAYOUT.staging.center
    moved = set_down_centres(plan, spot, table_z)
    assert np.min(moved[:, 2]) == pytest.approx(table_z + CUBE / 2, abs=1e-6)
    assert np.allclose(moved - moved[0], centres - centres[0])  # same orientation, only moved
    steps = take_out_steps(plan, spot, table_z, MotionSettings())
    assert [s.name for s in steps][:4] == ["open", "above_piece", "descend", "grasp"]
    assert np.allclose(steps[2].tcp, grip) and steps[-2].kind == "open"


def test_a_set_down_piece_rests_on_the_table_with_a_grown_covariance():
    pieces = PiecesSection()
    pieces.estimates["T"] = PieceEstimate("T", np.zeros((4, 3)), np.eye(6) * 1e-8, 0.0, PieceLocation.ON_STAND, CUBE)
    centres = np.full((4, 3), 0.2)
    set_down(pieces, "T", centres, 9.0)
    estimate = pieces.estimates["T"]
    assert estimate.location is PieceLocation.ON_TABLE and estimate.last_seen == 9.0
    assert np.allclose(estimate.cube_centres, centres) and estimate.cube_size == CUBE
    assert estimate.position_sigma == pytest.approx(0.01) and estimate.rotation_sigma == pytest.approx(0.2)


def table_grid(letter: str, x: float, y: float, yaw: float = 0.0) -> RestingGrid:
    """`letter` lying flat on the table, its first cube centred at (x, y)."""
    z = DEFAULT_LAYOUT.table_height + CUBE / 2
    return RestingGrid(yaw, np.array([x, y, z]), normalize(piece_by_name(letter).cells), CUBE)


def test_a_piece_lying_in_the_assembly_footprint_is_found_and_one_on_the_staging_area_is_not():
    area = assembly_area(DEFAULT_LAYOUT)
    (lx, ly), (hx, hy) = area
    sx, sy = DEFAULT_LAYOUT.staging.center
    # V's first cube 10 mm beyond the footprint's high-x edge, its others (yaw pi: -x) back over it.
    grids = {"L": table_grid("L", (lx + hx) / 2, (ly + hy) / 2, 0.4), "T": table_grid("T", sx, sy),
             "V": table_grid("V", hx + 0.01, (ly + hy) / 2, np.pi)}
    assert pieces_in_footprint(grids, (), area) == ["L", "V"]
    assert pieces_in_footprint(grids, ("L",), area) == ["V"]  # a placed piece belongs there
    assert pieces_in_footprint({"T": grids["T"], "V": table_grid("V", hx + 0.01, (ly + hy) / 2)}, (), area) == []


def test_the_footprint_is_cleared_after_blocking_failures_only_and_at_most_three_times():
    collision = Failure(1.0, FailureCategory.PLANNING, "collision", "root/plan_grasp", "held touches piece:L[3]", "B")
    driver = Failure(1.0, FailureCategory.EXECUTION, "driver_error", "root/place", "arm failed", "A")
    stop = Failure(1.0, FailureCategory.EXECUTION, "stop", "root/place", "stopped", "A")
    slip = Failure(1.0, FailureCategory.GRASP, "slip", "root/place", "left the gripper", "L")
    assert wants_footprint_cleared(collision, ["L"], 0) and wants_footprint_cleared(driver, ["L"], 0)
    assert wants_footprint_cleared(sequence_failure(), ["L"], MAX_FOOTPRINT_CLEARS - 1)
    assert not wants_footprint_cleared(collision, ["L"], MAX_FOOTPRINT_CLEARS)
    assert not wants_footprint_cleared(collision, [], 0)
    assert not wants_footprint_cleared(stop, ["L"], 0) and not wants_footprint_cleared(slip, ["L"], 0)
    remedies = [(1.0, "planning/collision", Remedy.CLEAR_FOOTPRINT.value), (2.0, "planning/collision", "take_out")]
    assert footprint_clears_so_far(remedies) == 1 and stand_clears_so_far(remedies) == 0


def test_a_piece_is_relocated_after_its_second_planning_failure_in_a_row_and_at_most_twice_per_run():
    flip = Failure(2.0, FailureCategory.PLANNING, "singularity", "root/plan_grasp", "no executable flip of P", "P")
    earlier_flip = Failure(1.0, FailureCategory.PLANNING, "singularity", "root/plan_grasp", "no flip of P", "P")
    slip = Failure(1.5, FailureCategory.GRASP, "slip", "root/place", "left the gripper", "P")
    other = Failure(1.5, FailureCategory.PLANNING, "no_ik", "root/plan_grasp", "no ik", "T")
    # Seed 30190: the second "no executable flip of P" in a row moves P (once choosing another placement failed).
    assert wants_relocation(flip, [earlier_flip], ["P", "T"], 0)
    assert wants_relocation(flip, [earlier_flip, other], ["P", "T"], MAX_RELOCATIONS - 1)
    assert not wants_relocation(flip, [], ["P"], 0)
    assert not wants_relocation(flip, [earlier_flip, slip], ["P"], 0)  # the last try of P failed otherwise
    assert not wants_relocation(flip, [earlier_flip], ["T"], 0)  # P is not lying on the table
    assert not wants_relocation(flip, [earlier_flip], ["P"], MAX_RELOCATIONS)
    assert not wants_relocation(slip, [earlier_flip], ["P"], 0)
    remedies = [(1.0, "planning/singularity", Remedy.RELOCATE.value), (2.0, "planning/collision", "take_out")]
    assert relocations_so_far(remedies) == 1 and footprint_clears_so_far(remedies) == 0
