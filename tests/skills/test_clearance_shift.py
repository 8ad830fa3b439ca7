"""The clearance shift of an insertion: it keeps CLEARANCE_MARGIN to placed neighbours where it can, balances the
gaps where it cannot, never makes the smallest gap worse than centring does, and keeps cubes near their cells."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.clearance import CLEARANCE_MARGIN, clearance_shift, face_gaps
from skills.nodes.geometry import MAX_CELL_ERROR, PLACE_GAP, assembly_point, planned_centres
from world_model.cell_layout import DEFAULT_LAYOUT as LAYOUT
from world_model.puzzle.board import board_of
from world_model.puzzle.figure import CUBE
from world_model.puzzle.solver import solution_ids, to_solution

SOLUTIONS = [[[tuple(int(v) for v in c) for c in p.cells] for p in to_solution(board_of(CUBE.cells), ids)]
             for ids in solution_ids(board_of(CUBE.cells), up_to="rotation+reflection")]


def gaps_along(axis: int, target, centres, owner) -> list[float]:
    """Face gaps (m) along `axis` from the target's planned cubes to the neighbours' (owner: cell -> centre)."""
    return face_gaps(LAYOUT, target, centres, owner, axes=(axis,))


def test_a_free_piece_stays_centred():
    assert np.allclose(clearance_shift(LAYOUT, [(0, 0, 0), (1, 0, 0), (0, 1, 0)], []), 0.0)
    assert np.allclose(clearance_shift(LAYOUT, [(1, 1, 1), (2, 1, 1)], []), 0.0)


def test_a_tight_neighbour_on_one_side_gets_the_margin():
    # An L along x with a foot at (2, 1); a V beside it: centred, V's (1, 1) is closer to L's foot (2, 1) than the
    # margin (1.75 mm with the 3 mm gap; 1.2 mm with 2 mm).
    l_cells = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 1, 0)]
    v_cells = [(1, 1, 0), (1, 2, 0), (0, 2, 0)]
    owner = dict(zip(l_cells, planned_centres(LAYOUT, l_cells), strict=True))
    centred = min(gaps_along(0, v_cells, planned_centres(LAYOUT, v_cells), owner))
    shift = clearance_shift(LAYOUT, v_cells, [(l_cells, (0.0, 0.0))])
    shifted = min(gaps_along(0, v_cells, planned_centres(LAYOUT, v_cells, None, shift), owner))
    assert centred < CLEARANCE_MARGIN - 0.001
    assert abs(shifted - CLEARANCE_MARGIN) < 1e-9
    assert shift[1] == 0.0  # nothing to clear along y beyond the margin the centring already gives


def test_a_piece_between_two_neighbours_gets_equal_gaps():
    # Two bars along y set down 2.5 mm and 0.5 mm towards the slot between them: centred, the bar between them
    # would have PLACE_GAP - 2.5 mm on one side and PLACE_GAP - 0.5 mm on the other; the slot is narrower than two
    # margins, so both gaps become PLACE_GAP - 1.5 mm.
    left, right = [(0, 1, 1), (0, 2, 1)], [(2, 1, 1), (2, 2, 1)]
    placed = [(left, (0.0025, 0.0)), (right, (-0.0005, 0.0))]
    target = [(1, 1, 1), (1, 2, 1)]
    shift = clearance_shift(LAYOUT, target, placed)
    owner = {c: x for cells, s in placed for c, x in zip(cells, planned_centres(LAYOUT, cells, None, s), strict=True)}
    gaps = gaps_along(0, target, planned_centres(LAYOUT, target, None, shift), owner)
    assert max(gaps) - min(gaps) < 1e-9
    assert abs(min(gaps) - (PLACE_GAP - 0.0015)) < 1e-9
    assert abs(shift[0] - 0.001) < 1e-9


@given(st.integers(0, len(SOLUTIONS) - 1), st.randoms(use_true_random=False))
def test_shift_never_worse_than_centring_and_stays_near_the_cells(index, rnd):
    pieces = SOLUTIONS[index]
    order = sorted(range(len(pieces)), key=lambda i: (min(c[2] for c in pieces[i]), rnd.random()))
    placed, owner = [], {}
    for i in order:
        cells = pieces[i]
        shift = clearance_shift(LAYOUT, cells, placed)
        centred, shifted = planned_centres(LAYOUT, cells), planned_centres(LAYOUT, cells, None, shift)
        for axis in (0, 1):
            before, after = gaps_along(axis, cells, centred, owner), gaps_along(axis, cells, shifted, owner)
            if before:
                assert min(after) >= min(min(before), CLEARANCE_MARGIN) - 1e-9
        cells_at = np.array([assembly_point(LAYOUT, c) for c in cells])
        assert np.all(np.abs(shifted - cells_at)[:, :2] <= MAX_CELL_ERROR + 1e-9)
        placed.append((cells, shift))
        owner.update(zip(cells, shifted, strict=True))


def test_slow_descent_starts_above_the_tallest_neighbour():
    from skills.nodes.geometry import SLOW_ABOVE_NEIGHBOURS, slow_descent_start

    target = [(1, 0, 0), (1, 1, 0)]
    place_z = 0.30  # TCP height with the piece on its seat
    assert slow_descent_start(LAYOUT, target, [], place_z) is None
    assert slow_descent_start(LAYOUT, target, [(2, 2, 2)], place_z) is not None  # diagonal in plan: beside
    far = [(0, 0, 0), (0, 0, 1), (0, 0, 2)]  # a column three high beside the floor-layer target
    start = slow_descent_start(LAYOUT, target, far, place_z)
    assert abs(start - (place_z + 3 * LAYOUT.cube_size + SLOW_ABOVE_NEIGHBOURS)) < 1e-9
    assert slow_descent_start(LAYOUT, [(0, 2, 0)], [(2, 0, 0)], place_z) is None  # two cells away: not beside


def test_the_insertion_slows_from_the_grasp_plans_height():
    from types import SimpleNamespace

    from skills.nodes.cell import MotionSettings
    from skills.nodes.place import transfer_steps
    from world_model.state import GraspPlan

    motion = MotionSettings()
    cell = SimpleNamespace(layout=LAYOUT, motion=motion)
    pose = np.eye(4)
    pose[:3, 3] = (0.5, 0.0, LAYOUT.table_height + 0.05)
    plain = GraspPlan("V", pose, pose, 0.025, np.zeros(6), np.zeros(6))
    slow = GraspPlan("V", pose, pose, 0.025, np.zeros(6), np.zeros(6), slow_from_z=pose[2, 3] + 0.06)
    by_name = {s.name: s for s in transfer_steps(plain, cell)}
    assert abs(by_name["lower"].tcp[2, 3] - (pose[2, 3] + motion.release_clearance + 0.012)) < 1e-9
    by_name = {s.name: s for s in transfer_steps(slow, cell)}
    assert abs(by_name["lower"].tcp[2, 3] - (pose[2, 3] + 0.06)) < 1e-9
    assert by_name["insert"].speed == motion.slow_line_speed
    assert abs(by_name["insert"].tcp[2, 3] - (pose[2, 3] + motion.release_clearance)) < 1e-9


def test_measured_offset_is_the_mean_in_plane_offset_and_feeds_the_neighbours_shift():
    from skills.nodes.geometry import measured_offset, neighbour_shifts
    from world_model.state import PlacedPiece

    cells = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 1, 0)]
    planned = planned_centres(LAYOUT, cells, None, (0.001, 0.0))
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 0.0004, planned.shape)
    noise[:, :2] -= noise[:, :2].mean(axis=0)
    measured = (planned + [0.0022, -0.0013, 0.0008] + noise)[::-1]  # any order of the fit's cubes
    offset = measured_offset(LAYOUT, cells, (0.001, 0.0), measured)
    assert np.allclose(offset, (0.0022, -0.0013), atol=1e-9)
    assert measured_offset(LAYOUT, cells, (0.001, 0.0), measured[:2] + [0.02, 0.0, 0.0]) is None  # nothing near
    piece = PlacedPiece("L", tuple(cells), 0.0, (0.001, 0.0), offset)
    (got_cells, got_shift), = neighbour_shifts([piece])
    assert got_cells == tuple(cells) and np.allclose(got_shift, (0.0032, -0.0013))


def test_a_look_after_a_flip_outweighs_the_flips_dead_reckoning():
    from skills.nodes.place import FLIP_RESULT_COVARIANCE
    from skills.perception.fusion import fuse_detection, model_centres

    reckoned = model_centres("L", 0.025) + [0.30, 0.20, 0.06]
    seen = reckoned + [0.0015, -0.0005, 0.0]  # where the piece really settled, 1.6 mm from the plan
    seen_covariance = np.diag([0.0005**2] * 3 + [np.radians(0.5) ** 2] * 3)
    fused = fuse_detection("L", 0.025, reckoned, FLIP_RESULT_COVARIANCE, 10.0, seen, seen_covariance, 12.0)
    assert np.max(np.linalg.norm(fused.cube_centres - seen, axis=1)) < 0.0002
    # With the confident covariance of the look before the flip, the fusion would split the difference.
    stale = fuse_detection("L", 0.025, reckoned, seen_covariance, 10.0, seen, seen_covariance, 12.0)
    assert np.max(np.linalg.norm(stale.cube_centres - seen, axis=1)) > 0.0006
