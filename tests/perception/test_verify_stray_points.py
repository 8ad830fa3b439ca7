"""Verify sees matter where no placed piece should be: a cube in a cell planned empty (the fourth cube of a P
placed as a V, trial seeds 20185 and 30246), and nothing in a correct partial assembly."""

import numpy as np
import pytest
from scene_render import (
    PALETTE,
    PlacedPiece,
    figure_frame,
    placed_cells,
    placed_pose,
    random_partial_assembly,
    verify_views,
)

from skills.perception.rigid import apply
from skills.perception.verification import stray_points
from world_model.cell_layout import DEFAULT_LAYOUT

S = DEFAULT_LAYOUT.cube_size
CUBE_CELLS = [(x, y, z) for x in range(3) for y in range(3) for z in range(3)]


def centres(cells) -> np.ndarray:
    # The renderer's figure: cells a cube apart from the figure frame's corner.
    return apply(figure_frame(), (np.asarray(sorted(cells), dtype=float).reshape(-1, 3) + 0.5) * S)


def scene(seed, count=4):
    plan = random_partial_assembly(np.random.default_rng(seed), count)
    pieces = [PlacedPiece(k, placed_pose(k, o, a), PALETTE[k]) for k, o, a in plan]
    cells = [placed_cells(k, o, a) for k, o, a in plan]
    return pieces, cells


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_correct_partial_assembly_shows_no_stray_points(seed):
    pieces, cells = scene(seed)
    filled = set().union(*cells)
    stray = stray_points(verify_views(pieces, seed), centres(filled), centres(set(CUBE_CELLS) - filled))
    assert len(stray) < 15


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_cube_of_the_last_piece_outside_its_plan_is_stray(seed):
    pieces, cells = scene(seed)
    last = cells[-1]
    # The last piece's highest cube is seen from above: planned empty, it is what a swapped piece brings along.
    extra = max(last, key=lambda c: (c[2], c))
    filled = set().union(*cells) - {extra}
    stray = stray_points(verify_views(pieces, seed), centres(filled), centres(set(CUBE_CELLS) - filled))
    assert len(stray) >= 100
    assert np.linalg.norm(np.median(stray, axis=0) - centres([extra])[0]) < S / 2


def test_nothing_is_stray_when_every_cell_is_planned_filled():
    pieces, cells = scene(0)
    assert stray_points(verify_views(pieces, 0), centres(CUBE_CELLS), np.zeros((0, 3))).shape == (0, 3)
