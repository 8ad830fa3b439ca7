"""Assembly verification on rendered frames: cell occupancy of partly built figures, and the pose check of the
piece just placed, including a wrongly placed one."""

import numpy as np
import pytest
from scene_render import (
    PALETTE,
    PlacedPiece,
    Scene,
    SceneRenderer,
    look_at,
    placed_cells,
    placed_pose,
    random_partial_assembly,
)

from skills.perception.rigid import make_transform
from skills.perception.verification import CellState, cell_occupancy, check_placement
from world_model.cell_layout import DEFAULT_LAYOUT

ALL_CELLS = [(i, j, k) for i in range(3) for j in range(3) for k in range(3)]
CENTRE = np.array([*DEFAULT_LAYOUT.cell_center((1, 1, 1))[:2], 0.0])


def views_of(pieces, seed):
    rng = np.random.default_rng(seed)
    renderer = SceneRenderer(Scene(pieces))
    poses = [look_at(CENTRE + [0, 0, 0.45], CENTRE)] + [
        look_at(CENTRE + [0.26 * np.cos(a), 0.26 * np.sin(a), 0.37], CENTRE) for a in (0.4, 2.0, 3.6, 5.2)
    ]
    try:
        return [renderer.view(p, rng) for p in poses]
    finally:
        renderer.close()


@pytest.mark.parametrize("seed", [3])
def test_occupancy_of_a_partly_built_assembly(seed):
    rng = np.random.default_rng(seed)
    plan = random_partial_assembly(rng, 4)
    pieces = [PlacedPiece(letter, placed_pose(letter, o, a), PALETTE[letter]) for letter, o, a in plan]
    filled = set().union(*(placed_cells(letter, o, a) for letter, o, a in plan))
    views = views_of(pieces, seed)
    states = cell_occupancy(views, ALL_CELLS)
    for cell in ALL_CELLS:
        assert states[cell] is not CellState.HIDDEN
        assert (states[cell] in (CellState.FILLED, CellState.FILLED_BELOW)) == (cell in filled), cell
    letter, orientation, anchor = plan[-1]
    others = set().union(*(placed_cells(p, o, a) for p, o, a in plan[:-1]))
    check = check_placement(views, letter, placed_pose(letter, orientation, anchor), others)
    assert check.within() and check.position_error < 0.001


def test_wrongly_placed_piece_is_caught():
    plan = random_partial_assembly(np.random.default_rng(1), 3)
    letter, orientation, anchor = plan[-1]
    planned = placed_pose(letter, orientation, anchor)
    # The last piece slipped: 6 mm along x and turned by 4 degrees about the vertical.
    slip = make_transform(np.eye(3), [0.006, 0.0, 0.0])
    turn = np.eye(4)
    c, s = np.cos(np.radians(4)), np.sin(np.radians(4))
    turn[:2, :2] = [[c, -s], [s, c]]
    actual = slip @ planned @ turn
    pieces = [PlacedPiece(p, placed_pose(p, o, a), PALETTE[p]) for p, o, a in plan[:-1]]
    pieces.append(PlacedPiece(letter, actual, PALETTE[letter]))
    views = views_of(pieces, 2)
    others = set().union(*(placed_cells(p, o, a) for p, o, a in plan[:-1]))
    check = check_placement(views, letter, planned, others)
    assert not check.within()
    assert abs(check.position_error - np.linalg.norm(actual[:3, 3] - planned[:3, 3])) < 0.0015
    assert abs(np.degrees(check.rotation_error) - 4.0) < 1.5
