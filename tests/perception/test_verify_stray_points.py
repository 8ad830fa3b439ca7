"""Verify sees matter where no placed piece should be: a cube in a cell planned empty (the fourth cube of a P
placed as a V, trial seeds 20185 and 30246), and nothing in a correct partial assembly."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scene_render import (
    PALETTE,
    PlacedPiece,
    figure_frame,
    placed_cells,
    placed_pose,
    random_partial_assembly,
    verify_views,
)

from skills.nodes.geometry import cells_beside_figure
from skills.perception.piece_models import piece_model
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


def _a_with_one_cube_beyond_x1():
    # An A placed with three cubes at x <= 1 and its fourth at x = 2: seen with a figure of the cells x <= 1.
    from world_model.puzzle.rotations import orientations

    for orientation in range(len(orientations(piece_model("A").cells))):
        cells = placed_cells("A", orientation, (1, 0, 0))
        if sum(c[0] == 2 for c in cells) == 1:
            return orientation, cells
    raise AssertionError("no such orientation")


def test_the_cube_a_wrong_piece_brings_beyond_the_figure_is_stray_beside_it():
    # Seed 70053: an A set into a V's cells at the figure's side; its fourth cube lay beyond the figure.
    orientation, cells = _a_with_one_cube_beyond_x1()
    pieces = [PlacedPiece("A", placed_pose("A", orientation, (1, 0, 0)), PALETTE["A"])]
    figure = [c for c in CUBE_CELLS if c[0] <= 1]
    planned = {c for c in cells if c[0] <= 1}
    views = verify_views(pieces, 0)
    empty_in_figure = set(figure) - planned
    beside = set(cells_beside_figure(planned, figure))
    assert (cells - planned) <= beside
    assert len(stray_points(views, centres(planned), centres(empty_in_figure))) < 15
    stray = stray_points(views, centres(planned), centres(empty_in_figure | beside))
    assert len(stray) >= 100
    assert np.linalg.norm(np.median(stray, axis=0) - centres(cells - planned)[0]) < S / 2


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_correct_partial_assembly_shows_nothing_beside_the_figure(seed):
    pieces, cells = scene(seed)
    filled = set().union(*cells)
    beside = set(cells_beside_figure(cells[-1], CUBE_CELLS))
    stray = stray_points(verify_views(pieces, seed), centres(filled), centres((set(CUBE_CELLS) - filled) | beside))
    assert len(stray) < 15


@given(st.sets(st.sampled_from(CUBE_CELLS), min_size=1, max_size=6))
def test_the_cells_beside_the_figure_share_a_face_and_leave_the_fixture_and_table_alone(cells):
    beside = set(cells_beside_figure(cells, CUBE_CELLS))
    for c in beside:
        assert c not in CUBE_CELLS and c[2] >= 0 and not (c[2] == 0 and (c[0] < 0 or c[1] < 0))
        assert any(sum(abs(a - b) for a, b in zip(c, d, strict=True)) == 1 for d in cells)
    for d in cells:
        for axis in range(3):
            for step in (-1, 1):
                n = tuple(v + step * (i == axis) for i, v in enumerate(d))
                if n not in CUBE_CELLS and n[2] >= 0 and not (n[2] == 0 and (n[0] < 0 or n[1] < 0)):
                    assert n in beside
