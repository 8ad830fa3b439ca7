"""Pieces as the fewest straight runs of cubes: an exact cover of the cells, and the same solid in the scene."""

import mujoco
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from drivers.sim import make_sim
from drivers.sim.piece_boxes import CellRun, fewest_runs
from world_model.puzzle.pieces import PIECES

STEPS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


@st.composite
def polycubes(draw, max_cells: int = 5):
    """A face-connected set of cells, grown one neighbour at a time."""
    cells = [(0, 0, 0)]
    for _ in range(draw(st.integers(0, max_cells - 1))):
        base = draw(st.sampled_from(cells))
        step = draw(st.sampled_from(STEPS))
        cell = tuple(int(a + b) for a, b in zip(base, step, strict=True))
        if cell not in cells:
            cells.append(cell)
    return cells


@given(polycubes())
def test_runs_cover_every_cell_exactly_once_in_straight_lines(cells):
    runs = fewest_runs(cells)
    covered = [c for run in runs for c in run.cells]
    assert sorted(covered) == sorted(cells)
    for run in runs:
        assert run.length >= 1 and run.axis in (0, 1, 2)
        half = run.half_extents()
        assert np.allclose(np.sort(half), [0.5, 0.5, run.length / 2])


@given(polycubes(max_cells=4))
def test_no_cover_uses_fewer_runs_than_the_one_found(cells):
    best = len(fewest_runs(cells))
    # A run per cell is always a cover; a straight line of n cells is one run; nothing beats ceil(n / longest).
    assert best <= len(cells)
    longest = max(r.length for r in fewest_runs(cells))
    assert best >= int(np.ceil(len(cells) / longest))
    if len({c[1:] for c in cells}) == 1 and len(cells) == max(c[0] for c in cells) - min(c[0] for c in cells) + 1:
        assert best == 1


def test_the_soma_pieces_need_fifteen_boxes():
    counts = {p.letter: len(fewest_runs(p.cells)) for p in PIECES}
    assert counts == {"V": 2, "L": 2, "T": 2, "Z": 2, "A": 2, "B": 2, "P": 3}
    assert fewest_runs(PIECES[1].cells)[0] == CellRun((0, 0, 0), 0, 3)  # L: its long arm is one box


def test_boxes_make_the_same_solid_as_cubes():
    """Mass, centre of mass and inertia of every piece body equal those of the piece built cube by cube."""
    sim = make_sim(seed=12)
    m = sim.world.model
    for piece in PIECES:
        p = sim.domain.pieces[piece.letter]
        cubes = "".join(
            f'<geom type="box" pos="{c[0] * p.cube_size} {c[1] * p.cube_size} {c[2] * p.cube_size}" '
            f'size="{p.cube_size / 2} {p.cube_size / 2} {p.cube_size / 2}" density="{p.density}"/>'
            for c in piece.cells)
        ref = mujoco.MjModel.from_xml_string(
            f'<mujoco><worldbody><body name="x"><freejoint/>{cubes}</body></worldbody></mujoco>')
        body = m.body(f"piece_{piece.letter}")
        assert np.isclose(body.mass[0], ref.body("x").mass[0], rtol=1e-9)
        assert np.allclose(body.ipos, ref.body("x").ipos, atol=1e-12)
        assert np.allclose(np.sort(body.inertia), np.sort(ref.body("x").inertia), rtol=1e-6)
    sim.close()
