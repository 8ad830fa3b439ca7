"""Righting a piece that rests tilted on a slanted face of its hull: when it counts as tilted, the grip across its
level axis with the tool turned by the tilt, the set-down that leaves it square and stable, and the half-round
turn that lets the tool tilt the other way (cube seed 50262: B set down after a take-out rested at 45 deg, the
chooser could only plan it as doubted, and the run ended in a dead end)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skills.nodes.geometry import resting_grid
from skills.nodes.righting import (
    MAX_RIGHTINGS,
    _axis_angle,
    righting_plans,
    rightings_so_far,
    stable_rest,
    tilt_deg,
    tilted_letters,
    turning_plans,
    wants_righting,
)
from skills.nodes.take_out import set_down_centres
from skills.perception.fusion import model_centres
from skills.recovery import Remedy
from world_model.failures import Failure, FailureCategory
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.rotations import normalize, orientations
from world_model.state import PieceEstimate, PieceLocation

CUBE = 0.025
TABLE_Z = -0.0086
# Seed 50262's estimate of B at its dead end (m): three cubes in a V across y-z at 45 deg, the fourth beside one.
B_50262 = np.array([[247.6, 267.4, 8.7], [247.8, 285.2, 26.2], [248.2, 302.8, 8.4], [273.2, 302.4, 8.6]]) / 1000


def tilted_piece(letter: str, axis: int, sign: int, yaw: float, xy=(0.3, -0.2)) -> np.ndarray:
    """`letter`'s cube centres turned by sign * 45 deg about its model x (0) or y (1) axis, then by `yaw`, resting on
    an edge."""
    turn = _axis_angle(np.eye(3)[axis], sign * math.pi / 4)
    centres = model_centres(letter, CUBE) @ turn.T @ _axis_angle(np.array([0.0, 0.0, 1.0]), yaw).T
    centres[:, 2] += TABLE_Z + CUBE / math.sqrt(2) - centres[:, 2].min()
    return centres + [xy[0], xy[1], 0.0]


def test_the_seed_50262_b_is_tilted_and_a_square_rest_is_not():
    assert tilt_deg("B", B_50262, CUBE) == pytest.approx(45.0, abs=2.0)
    square = model_centres("T", CUBE) + [0.3, 0.1, TABLE_Z + CUBE / 2]
    assert tilt_deg("T", square, CUBE) == pytest.approx(0.0, abs=1e-6)
    estimates = {k: PieceEstimate(k, c, np.eye(6), 0.0, PieceLocation.ON_TABLE, CUBE)
                 for k, c in (("B", B_50262), ("T", square))}
    assert tilted_letters(estimates, ["B", "T", "V"]) == ["B"]


def test_the_righting_of_the_seed_50262_b_takes_the_turn_onto_a_stable_rest_only():
    plans = righting_plans("B", B_50262, CUBE, TABLE_Z)
    assert plans
    for plan in plans:
        down = set_down_centres(plan, (0.2, 0.35), TABLE_Z)
        assert tilt_deg("B", down, CUBE) < 2.0
        assert stable_rest(resting_grid(down, CUBE, TABLE_Z).cells)
    # The other 45 deg turn stands B on one cube: released there it tipped back (the first try of this remedy).
    assert not stable_rest(((0, 0, 0), (0, 0, 1), (0, 1, 1), (1, 1, 1)))
    assert stable_rest(((0, 0, 1), (0, 1, 1), (0, 1, 0), (1, 1, 0)))


@settings(max_examples=60, deadline=None)
@given(st.sampled_from(PIECE_LETTERS), st.integers(0, 1), st.sampled_from((1, -1)), st.floats(-math.pi, math.pi))
def test_a_righting_grips_across_the_level_axis_and_sets_the_piece_down_square(letter, axis, sign, yaw):
    centres = tilted_piece(letter, axis, sign, yaw)
    assert tilt_deg(letter, centres, CUBE) == pytest.approx(45.0, abs=1e-3)
    shapes = set(orientations(piece_by_name(letter).cells))
    for plan in righting_plans(letter, centres, CUBE, TABLE_Z):
        grip = plan.transfer.place_tcp
        closing = grip[:3, 0]
        assert abs(closing[2]) < 1e-9  # the closing axis lies level
        assert np.degrees(np.arccos(-grip[2, 2])) == pytest.approx(45.0, abs=1e-3)  # the tool turned by the tilt
        # The fingers stand outside every cube along the closing axis, and close on the piece's extremes.
        along = (centres - grip[:3, 3]) @ closing
        assert np.max(np.abs(along)) == pytest.approx(plan.transfer.width / 2 - CUBE / 2, abs=1e-6)
        down = set_down_centres(plan, (0.2, 0.35), TABLE_Z)
        assert tilt_deg(letter, down, CUBE) < 1e-3
        assert np.min(down[:, 2]) == pytest.approx(TABLE_Z + CUBE / 2, abs=1e-6)
        grid = resting_grid(down, CUBE, TABLE_Z)
        assert normalize(grid.cells) in shapes and stable_rest(grid.cells)
        # The piece keeps its shape in the hand (a rigid turn about the grip).
        assert np.allclose(np.linalg.norm(down - down[0], axis=1), np.linalg.norm(centres - centres[0], axis=1))


def test_every_piece_tilted_about_a_spanning_axis_has_a_righting():
    """Each piece has, for some axis it can lie tilted about, a stable righting (a Z tilted about its long axis has
    no column spanning it, so it has none about that axis)."""
    for letter in PIECE_LETTERS:
        found = [bool(righting_plans(letter, tilted_piece(letter, axis, sign, 0.4), CUBE, TABLE_Z))
                 for axis in range(2) for sign in (1, -1)]
        assert any(found), letter


def test_a_turn_sets_the_piece_down_still_tilted_half_round_and_the_righting_then_tilts_the_tool_the_other_way():
    turns = turning_plans("B", B_50262, CUBE)
    assert turns
    plan = turns[0]
    grip = plan.transfer.place_tcp
    assert np.allclose(grip[:3, 2], [0.0, 0.0, -1.0])  # top-down
    down = set_down_centres(plan, (0.2, 0.35), TABLE_Z)
    assert tilt_deg("B", down, CUBE) == pytest.approx(tilt_deg("B", B_50262, CUBE), abs=1e-6)
    # Lowest corner on the table: a cube at 45 deg reaches CUBE / sqrt(2) below its centre.
    assert np.min(down[:, 2]) - CUBE / math.sqrt(2) == pytest.approx(TABLE_Z, abs=0.002)
    before = righting_plans("B", B_50262, CUBE, TABLE_Z)[0].transfer.place_tcp[:3, 2]
    after = righting_plans("B", down, CUBE, TABLE_Z)[0].transfer.place_tcp[:3, 2]
    assert before[:2] @ after[:2] < -0.4  # the tool now leans the opposite way in the world


def test_righting_is_wanted_for_a_dead_end_with_a_tilted_piece_within_the_budget():
    dead_end = Failure(1.0, FailureCategory.SEQUENCE, "no_legal_placement", "root/choose", "no build order")
    planning = Failure(1.0, FailureCategory.PLANNING, "no_ik", "root/grasp", "no ik", "B")
    assert wants_righting(dead_end, ["B"], 0) and wants_righting(dead_end, ["B"], MAX_RIGHTINGS - 1)
    assert not wants_righting(dead_end, ["B"], MAX_RIGHTINGS)
    assert not wants_righting(dead_end, [], 0) and not wants_righting(planning, ["B"], 0)
    remedies = [(1.0, "sequence/no_legal_placement", Remedy.RIGHT.value), (2.0, "x/y", Remedy.TAKE_OUT.value)]
    assert rightings_so_far(remedies) == 1
