"""Top-down transfer geometry: grids from cube centres, the quarter-turn predicate, and transfers that land
the cubes exactly on their target cells."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.geometry import (
    PLACE_GAP,
    assembly_point,
    grasp_runs,
    plan_transfers,
    quarter_turn_to,
    resting_grid,
)
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.figure import CUBE
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.placements import placements

S = DEFAULT_LAYOUT.cube_size


def resting_centres(letter: str, yaw: float, xy=(0.3, 0.3), table_z: float = 0.004, size: float = S) -> np.ndarray:
    cells = np.array(piece_by_name(letter).cells, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return (cells * size) @ rot.T + np.array([xy[0], xy[1], table_z + size / 2])


@given(st.sampled_from(PIECE_LETTERS), st.floats(-math.pi, math.pi))
def test_grid_recovers_cells_up_to_a_quarter_turn(letter, yaw):
    grid = resting_grid(resting_centres(letter, yaw), S, 0.0)
    assert quarter_turn_to(grid.cells, piece_by_name(letter).cells) is not None
    assert min(c[2] for c in grid.cells) == 0


@given(st.sampled_from(PIECE_LETTERS), st.floats(-math.pi, math.pi), st.floats(-0.0004, 0.0004), st.data())
def test_transfer_centres_every_cube_on_its_cell(letter, yaw, size_error, data):
    # Randomised pieces are a fraction of a millimetre off the nominal cube; the cells are PLACE_GAP wider apart.
    table_z, size = 0.004, S + size_error
    centres = resting_centres(letter, yaw, table_z=table_z, size=size)
    grid = resting_grid(centres, size, 0.0)
    options = [p for p in placements(letter, CUBE.cells) if quarter_turn_to(grid.cells, p.cells) is not None
               and min(c[2] for c in p.cells) == 0]
    target = data.draw(st.sampled_from(options))
    transfers = plan_transfers(grid, target.cells, frozenset(), DEFAULT_LAYOUT, table_z=table_z)
    if not transfers:
        return
    expected = np.array([assembly_point(DEFAULT_LAYOUT, c, table_z) for c in target.cells])
    for t in transfers:
        move = t.place_tcp @ np.linalg.inv(t.pick_tcp)
        moved = centres @ move[:3, :3].T + move[:3, 3]
        nearest = np.argmin(np.linalg.norm(moved[:, None] - expected[None], axis=2), axis=1)
        assert sorted(nearest.tolist()) == list(range(len(expected)))  # one cube per cell
        off = moved[:, :2] - expected[nearest, :2]
        # Centred on the cells whichever run is gripped: no cube is more than its distance from the centroid
        # (at most 1.3 cells in a cube piece) times the pitch difference off.
        np.testing.assert_allclose(off.mean(axis=0), 0.0, atol=1e-9)
        assert np.max(np.linalg.norm(off, axis=1)) <= 1.3 * abs(PLACE_GAP - size_error) + 1e-9
        assert abs(t.place_tcp[2, 2] + 1.0) < 1e-9  # still pointing straight down


def test_an_upright_rotation_is_not_reachable_by_a_top_grasp():
    flat = ((0, 0, 0), (1, 0, 0), (0, 1, 0))
    standing = ((0, 0, 0), (1, 0, 0), (0, 0, 1))
    assert quarter_turn_to(flat, standing) is None
    assert quarter_turn_to(flat, ((0, 0, 0), (0, 1, 0), (1, 1, 0))) is not None


def test_fingers_need_free_cells_beside_the_run():
    line = ((0, 0, 0), (1, 0, 0), (2, 0, 0))
    free = grasp_runs(line, S)
    assert any(r.axis == 0 for r in free)
    blocked = grasp_runs(line, S, frozenset({(-1, 0, 0)}))
    assert not any(r.axis == 0 for r in blocked)
