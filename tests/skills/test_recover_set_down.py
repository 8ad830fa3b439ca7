"""Recover's set-down of a held piece: the piece goes down as high in the grip as it was picked, on the table
that was measured (seed 71296: on a table 6 mm up, the fingers pressed into it after every stop)."""

from hypothesis import given
from hypothesis import strategies as st

from skills.nodes.recover import set_down_grasp_z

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
