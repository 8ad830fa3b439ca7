"""The trial's collision monitor: which simulator contacts count as collisions."""

from __future__ import annotations

from trees.safety_monitor import robot_contacts

L, R = "finger_l_body", "finger_r_body"


def test_arm_links_housing_and_camera_always_count():
    pairs = [("link_5", "piece_V"), ("table", "rg2"), ("d435i", "regrasp_stand")]
    assert robot_contacts(pairs, "piece_V") == {("link_5", "piece_V"), ("rg2", "table"), ("d435i", "regrasp_stand")}


def test_fingers_on_the_planned_piece_are_a_grasp():
    assert robot_contacts([(L, "piece_T")], "piece_T") == set()


def test_a_piece_held_by_both_fingers_is_a_grasp_even_without_a_plan():
    # Recover sets a held piece down, or takes a placed one out: no planned grasp names it.
    assert robot_contacts([(L, "piece_A"), ("piece_A", R)], None) == set()


def test_one_finger_on_another_piece_counts():
    pairs = [(L, "piece_T"), (R, "piece_T"), (R, "piece_L")]
    assert robot_contacts(pairs, "piece_T") == {(R, "piece_L")}
    assert robot_contacts([(L, "piece_L")], "piece_T") == {(L, "piece_L")}
    assert robot_contacts([(L, "table")], None) == {(L, "table")}
    assert robot_contacts([(L, "table"), (R, "table")], None) == {(L, "table"), (R, "table")}


def test_robot_self_contacts_do_not_count():
    assert robot_contacts([("link_6", "rg2"), (L, R), ("rg2", L)], None) == set()
