"""The placed piece's fit keeps to its own points when a neighbour sits a little high: depth noise lifts the
neighbour's top face out of any fixed box around its cubes (trial seed 20073: L 1.3 mm high, T's fit 6 mm off)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scene_render import (
    PALETTE,
    PlacedPiece,
    placed_cells,
    placed_pose,
    random_partial_assembly,
    verify_views,
)

from skills.perception.verification import check_placement, nearer_own_cubes
from world_model.cell_layout import DEFAULT_LAYOUT

S = DEFAULT_LAYOUT.cube_size
LIFT = 0.0015  # m: how high the earlier pieces sit


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_last_piece_fit_ignores_a_lifted_neighbour(seed):
    plan = random_partial_assembly(np.random.default_rng(seed), 5)
    pieces = []
    for k, (letter, orientation, anchor) in enumerate(plan):
        pose = placed_pose(letter, orientation, anchor)
        if k < len(plan) - 1:
            pose = pose.copy()
            pose[2, 3] += LIFT
        pieces.append(PlacedPiece(letter, pose, PALETTE[letter]))
    letter, orientation, anchor = plan[-1]
    others = set().union(*(placed_cells(p, o, a) for p, o, a in plan[:-1]))
    check = check_placement(verify_views(pieces, seed), letter, placed_pose(letter, orientation, anchor), others)
    assert check.position_error < 0.0015


@given(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4), st.floats(0.0006, 0.0016), st.floats(-0.004, 0.004))
def test_points_go_to_the_nearest_cube(fx, fy, lift, noise):
    """A point on the top face of the neighbour (one cube along -x, sitting `lift` m high) stays the
    neighbour's whatever the depth noise; one on the piece's own top face stays the piece's."""
    own, neighbour = np.array([[0.0, 0.0, 0.0]]), np.array([[-S, 0.0, 0.0]])
    on_neighbour = np.array([[-S + fx * S, fy * S, S / 2 + lift + noise]])
    on_own = np.array([[fx * S, fy * S, S / 2 + noise]])
    assert not nearer_own_cubes(on_neighbour, own, neighbour)[0]
    assert nearer_own_cubes(on_own, own, neighbour)[0]
