"""Recover's set-down of a held piece: the piece goes down as high in the grip as it was picked, on the table
that was measured (seed 71296: on a table 6 mm up, the fingers pressed into it after every stop), and is booked
where it lies."""

from dataclasses import dataclass

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.geometry import top_down_pose
from skills.nodes.recover import cubes_apart, free_spot, free_spots, held_set_down_centres, set_down_grasp_z

CUBE = 0.025
heights = st.floats(-0.01, 0.01)
grips = st.floats(0.005, 0.07)


@given(heights, grips)
def test_a_piece_picked_from_the_table_goes_down_at_its_pick_height(floor, grip):
    assert abs(set_down_grasp_z(floor + grip, floor, floor, False, CUBE) - (floor + grip)) < 1e-12


@given(heights, grips, st.floats(0.05, 0.2))
def test_a_piece_picked_from_the_stand_goes_down_on_the_table_as_high_in_the_grip(floor, grip, stand):
    z = set_down_grasp_z(floor + stand + grip, floor + stand, floor, False, CUBE)
    assert abs((z - floor) - grip) < 1e-12


def test_a_flip_cut_short_goes_down_a_cube_higher_and_no_support_means_the_table():
    assert abs(set_down_grasp_z(0.0185, 0.006, 0.006, True, CUBE) - (0.0185 + CUBE)) < 1e-12
    assert abs(set_down_grasp_z(0.0185, None, 0.006, False, CUBE) - 0.0185) < 1e-12


@given(st.floats(-3.2, 3.2), st.floats(-3.2, 3.2), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), heights)
def test_a_set_down_piece_is_booked_rigidly_moved_with_the_grip_and_resting_on_the_table(yaw_pick, yaw_down, x, y, floor):
    def tcp(yaw, position):
        return top_down_pose(np.asarray(position, dtype=float), yaw)

    centres = np.array([[0.30, 0.10, 0.0125], [0.325, 0.10, 0.0125], [0.30, 0.125, 0.0125], [0.30, 0.125, 0.0375]])
    pick = tcp(yaw_pick, [0.31, 0.11, 0.02])
    down = tcp(yaw_down, [x, y, floor + 0.05])
    booked = held_set_down_centres(pick, centres, down, floor, CUBE)
    distances = np.linalg.norm(centres[:, None] - centres[None], axis=2)
    assert np.allclose(np.linalg.norm(booked[:, None] - booked[None], axis=2), distances, atol=1e-9)
    assert abs(booked[:, 2].min() - (floor + CUBE / 2)) < 1e-9
    # The grasp point stays over the same spot of the piece: the TCP's offset from the cubes turns with the grip.
    assert np.allclose(booked.mean(axis=0)[:2] - down[:2, 3],
                       (down[:3, :3] @ pick[:3, :3].T @ (centres.mean(axis=0) - pick[:3, 3]))[:2], atol=1e-9)


@dataclass(frozen=True)
class _Area:
    center: tuple[float, float]
    size: tuple[float, float]


points = st.lists(st.tuples(st.floats(0.1, 0.5), st.floats(0.2, 0.45)), min_size=1, max_size=12)


@given(points)
def test_free_spots_come_farthest_from_the_occupied_points_first_and_stay_in_the_area(occupied):
    area, occupied = _Area((0.3, 0.32), (0.36, 0.22)), np.array(occupied)
    spots = free_spots(area, occupied, margin=0.05)
    clearance = [float(np.min(np.linalg.norm(occupied - np.array(p), axis=1))) for p in spots]
    assert all(a >= b - 1e-12 for a, b in zip(clearance, clearance[1:], strict=False))
    assert spots[0] == free_spot(area, occupied, margin=0.05)
    assert all(abs(x - 0.3) <= 0.13 + 1e-9 and abs(y - 0.32) <= 0.06 + 1e-9 for x, y in spots)


@given(st.floats(-3.2, 3.2), st.floats(0.0, 0.03))
def test_cubes_apart_holds_beyond_a_diagonal_and_the_margin_whatever_the_direction(angle, extra):
    direction = np.array([np.cos(angle), np.sin(angle), 0.0])
    centres = np.array([[0.0, 0.0, 0.0125], [CUBE, 0.0, 0.0125]])
    reach = CUBE * np.sqrt(2.0) + 0.01
    # The nearer cube of the pair along `direction`: another cube `reach + extra` from it is apart from both, one a
    # millimetre inside the reach is not.
    nearer = centres[1] if direction[0] > 0 else centres[0]
    assert cubes_apart(centres, (nearer + direction * (reach + extra + 1e-9))[None], CUBE, 0.01)
    assert not cubes_apart(centres, (nearer + direction * (reach - 0.001))[None], CUBE, 0.01)
