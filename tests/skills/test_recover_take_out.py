"""Taking a misplaced piece back out: the world-model transition, the grasp that lifts it out, and planning a
build while a piece is not seen."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.cell import MotionSettings
from skills.nodes.geometry import RestingGrid, assembly_point
from skills.nodes.sequence import figure_solutions, plan_sequence
from skills.nodes.take_out import (
    set_down_centres,
    take_out_all_order,
    take_out_order,
    take_out_plan,
    take_out_steps,
)
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.figure import CUBE
from world_model.puzzle.rotations import normalize
from world_model.state import (
    AssemblySection,
    PieceEstimate,
    PieceLocation,
    PiecesSection,
    PlacedPiece,
    take_out,
)

SOLUTION = figure_solutions(tuple(CUBE.cells))[0]


def built(upto: int) -> AssemblySection:
    """The cube's first solution with its first `upto` placements, in the order the exact planner builds it."""
    grids = {k: RestingGrid(0.0, np.zeros(3), normalize(cells), 0.025) for k, cells in SOLUTION}
    order = plan_sequence(CUBE.cells, [], grids, DEFAULT_LAYOUT)
    assert order is not None
    assembly = AssemblySection("cube", tuple(CUBE.cells))
    assembly.placed = [PlacedPiece(k, cells, float(i)) for i, (k, cells) in enumerate(order[:upto])]
    return assembly


def test_resting_on_lists_the_pieces_above_top_down_and_transitively():
    assembly = AssemblySection("t", ())
    assembly.placed = [PlacedPiece("L", ((0, 0, 0), (1, 0, 0)), 0.0), PlacedPiece("T", ((1, 0, 1), (2, 0, 1)), 1.0),
                       PlacedPiece("Z", ((2, 0, 2),), 2.0), PlacedPiece("V", ((5, 5, 0), (5, 5, 1)), 3.0)]
    assert assembly.resting_on("L") == ("Z", "T")
    assert assembly.resting_on("T") == ("Z",)
    assert assembly.resting_on("Z") == ()
    assert assembly.resting_on("A") == ()


def test_take_out_unplaces_the_piece_and_leaves_it_on_the_table_with_a_grown_covariance():
    assembly, pieces = AssemblySection("t", ()), PiecesSection()
    assembly.placed = [PlacedPiece("L", ((0, 0, 0),), 0.0), PlacedPiece("T", ((1, 0, 0),), 1.0)]
    pieces.estimates["L"] = PieceEstimate("L", np.zeros((1, 3)), np.eye(6) * 1e-8, 0.0, PieceLocation.PLACED)
    centres = np.array([[0.3, 0.2, 0.0125]])
    removed = take_out(assembly, pieces, "L", centres, 5.0)
    assert removed == PlacedPiece("L", ((0, 0, 0),), 0.0)
    assert assembly.placed_letters == ("T",)
    estimate = pieces.estimates["L"]
    assert estimate.location is PieceLocation.ON_TABLE and estimate.last_seen == 5.0
    assert np.allclose(estimate.cube_centres, centres)
    assert estimate.position_sigma == pytest.approx(0.01) and estimate.rotation_sigma == pytest.approx(0.2)
    # Not found where it was believed to be: its location is unknown, so the next look searches for it.
    assert take_out(assembly, pieces, "T", None, 6.0) is not None
    assert pieces.estimates["T"].location is PieceLocation.UNKNOWN and not assembly.placed
    assert take_out(assembly, pieces, "T", None, 7.0) is None


@given(st.integers(1, 7))
def test_the_last_placed_piece_can_be_gripped_where_it_sits_and_set_down(upto):
    assembly = built(upto)
    last = assembly.placed[-1]
    plan = take_out_plan(DEFAULT_LAYOUT, assembly, last.letter)
    assert plan is not None, f"no grasp takes {last.letter} out of {assembly.placed_letters}"
    expected = np.array([assembly_point(DEFAULT_LAYOUT, c) for c in last.cells])
    assert np.allclose(plan.centres, expected)
    # The grasp holds the piece between its lowest and highest cube centre, above its bottom.
    grip = plan.transfer.place_tcp[:3, 3]
    assert expected[:, 2].min() - 0.013 < grip[2] < expected[:, 2].max() + 0.013
    assert plan.grasp_height > 0.0
    table_z = DEFAULT_LAYOUT.table_height
    moved = set_down_centres(plan, (0.3, 0.3), table_z)
    assert np.min(moved[:, 2]) == pytest.approx(table_z + 0.0125, abs=1e-6)
    assert np.allclose(moved - moved[0], expected - expected[0])
    steps = take_out_steps(plan, (0.3, 0.3), table_z, MotionSettings())
    assert [s.name for s in steps][:4] == ["open", "above_piece", "descend", "grasp"]
    assert steps[4].held is True and steps[-2].kind == "open"



@given(st.integers(0, 6))
def test_any_placed_piece_comes_out_after_the_later_ones_that_hold_it_in(index):
    assembly = built(7)
    letter = assembly.placed[index].letter
    order = take_out_order(DEFAULT_LAYOUT, assembly, letter)
    assert order[-1] == letter
    later = assembly.placed_letters[index + 1:]
    assert order[:-1] == tuple(reversed(later))[:len(order) - 1]  # a suffix of the build, undone backwards
    for k in order:  # every piece in turn has a grasp and nothing on top of it
        assert not assembly.resting_on(k)
        assert take_out_plan(DEFAULT_LAYOUT, assembly, k) is not None
        assembly.remove(k)
    assert take_out_order(DEFAULT_LAYOUT, assembly, letter) == ()


@given(st.lists(st.integers(0, 6), min_size=1, max_size=4, unique=True))
def test_every_piece_a_verify_found_off_comes_out_each_once_after_what_holds_it_in(indices):
    assembly = built(7)
    letters = [assembly.placed[i].letter for i in indices]
    order = take_out_all_order(DEFAULT_LAYOUT, assembly, letters)
    assert set(letters) <= set(order) and len(order) == len(set(order))
    assert order[:len(take_out_order(DEFAULT_LAYOUT, assembly, letters[0]))] == \
        take_out_order(DEFAULT_LAYOUT, assembly, letters[0])  # the worst comes out first
    for k in order:  # undone in a feasible order: nothing on top and a grasp with room for each
        assert not assembly.resting_on(k)
        assert take_out_plan(DEFAULT_LAYOUT, assembly, k) is not None
        assembly.remove(k)
    assert take_out_all_order(DEFAULT_LAYOUT, built(7), []) == ()


@given(st.sampled_from([k for k, _ in SOLUTION]))
def test_a_build_goes_on_with_a_piece_not_seen_which_is_never_the_next_step(missing):
    grids = {k: RestingGrid(0.0, np.zeros(3), normalize(cells), 0.025) for k, cells in SOLUTION if k != missing}
    assert plan_sequence(CUBE.cells, [], grids, DEFAULT_LAYOUT) is None  # six pieces cannot fill the cube
    order = plan_sequence(CUBE.cells, [], grids, DEFAULT_LAYOUT, unknown=frozenset({missing}))
    assert order is not None and order[0][0] != missing
    assert sorted(k for k, _ in order) == sorted(k for k, _ in SOLUTION)
