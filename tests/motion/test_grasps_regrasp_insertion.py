"""Resting poses, top-down grasps, the regrasp graph for every piece and orientation, and finger clearance
at insertion on hand-built cases."""

import numpy as np
import pytest

from skills.motion.grasps import (
    CUBE,
    RELEASE_GAP,
    boxes_overlap,
    cell_boxes,
    is_stable,
    rest_cells,
    rest_classes,
    stable_classes,
    tool_boxes,
    top_down_grasps,
    world_boxes,
)
from skills.motion.insertion import graspable, insertion_grasps
from skills.motion.regrasp import (
    class_graph,
    minimum_regrasps,
    regrasp_sequences,
    target_classes,
    tilted_places,
)
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.placements import placements
from world_model.puzzle.rotations import ROTATIONS, orientations
from world_model.robot.tooling import RG2


def test_cube_size_matches_layout():
    assert CUBE == DEFAULT_LAYOUT.cube_size


def test_stability_by_hand():
    assert is_stable(((0, 0, 0), (1, 0, 0), (0, 1, 0)))  # V flat
    assert not is_stable(((0, 0, 0), (1, 0, 1)))  # overhang: centre of mass on the support edge
    assert not is_stable(((0, 0, 0), (0, 0, 1), (1, 0, 1), (2, 0, 1)))  # a long arm over one cube
    assert is_stable(((0, 0, 0), (1, 0, 0), (2, 0, 0), (1, 0, 1)))  # T upright on its bar


def test_every_piece_has_six_classes_and_stable_ones_have_grasps():
    for letter in PIECE_LETTERS:
        classes = rest_classes(letter)
        assert len(classes) == 6 and all(len(v) == 4 for v in classes.values())
        assert len(stable_classes(letter)) >= 4
        for key in stable_classes(letter):
            grasps = top_down_grasps(rest_cells(letter, classes[key][0]))
            assert grasps, (letter, key)
            for g in grasps:
                assert 0 < g.width <= RG2.stroke_max - 2 * RELEASE_GAP


def test_grasp_rejects_a_row_whose_upper_cube_sticks_out():
    # Two cubes in row y=0, layer 0, and a cube above sticking out at x=-1... normalised: cells below.
    cells = ((1, 0, 0), (2, 0, 0), (0, 0, 1), (1, 0, 1))
    layer0_x = [g for g in top_down_grasps(cells) if g.axis == 0 and g.tcp[2] == 0.5]
    assert layer0_x == []  # the left finger would hit cube (0, 0, 1) on the way down
    assert any(g.axis == 0 and g.tcp[2] == 1.5 for g in top_down_grasps(cells))


def test_finger_boxes_touch_but_do_not_overlap_the_contact_faces():
    g = [g for g in top_down_grasps(((0, 0, 0), (1, 0, 0))) if g.axis == 0][0]
    closed = world_boxes(tool_boxes(g.width), g.tool_rotation(), np.asarray(g.tcp) * CUBE)
    fingers = closed[:2]
    assert sorted([fingers[0, 1, 0], fingers[1, 0, 0]]) == pytest.approx([0.0, 2 * CUBE])
    assert not boxes_overlap(closed, cell_boxes(((0, 0, 0), (1, 0, 0))))
    assert boxes_overlap(closed, cell_boxes(((0, 0, 0), (1, 0, 0)), slack=-0.001))


def test_regrasp_plans_for_every_piece_orientation_and_start():
    for letter in PIECE_LETTERS:
        graph = class_graph(letter)
        # Classes a piece can be set down in on the stand (V's "corner up" classes balance on one cube with the
        # centre of mass 4.2 mm from its edge: stable on the table's margin, not on the stand's 5 mm one).
        landing = {b for a in graph for b, _ in graph[a]}
        if letter != "V":
            assert landing == set(stable_classes(letter))
        for orientation in range(len(orientations(piece_by_name(letter).cells))):
            goals = target_classes(letter, orientation)
            for start in stable_classes(letter):
                reachable = start in goals or bool(goals & landing)
                sequences = regrasp_sequences(letter, start, goals)
                minimum = minimum_regrasps(letter, start, orientation)
                assert (minimum is not None) == reachable, (letter, orientation, start)
                if minimum is None:
                    continue
                assert minimum <= 2
                assert (minimum == 0) == (start in goals)
                lengths = [len(s) - 1 for s in sequences]
                assert lengths == sorted(lengths) and lengths[0] == minimum
                for seq in sequences:
                    assert seq[0] == start and seq[-1] in goals
                    for a, b in zip(seq, seq[1:], strict=False):
                        assert b in dict(graph[a])


def test_tilted_place_turns_the_piece_90_degrees_about_the_closing_axis():
    for letter in "VLTP":
        rotation = rest_classes(letter)[(0, 0, -1)][0]
        for place in tilted_places(letter, rotation):
            turn = ROTATIONS[place.new_rotation] @ ROTATIONS[rotation].T
            axis = np.zeros(3)
            axis[place.grasp.axis] = 1.0
            np.testing.assert_allclose(turn @ axis, axis)  # the closing axis is the turn's axis
            assert abs(np.trace(turn) - 1.0) < 1e-9  # a 90 deg turn
            assert place.drop <= 0.002  # released within 2 mm of the stand's top
            # The pads still hold the same faces: the TCP lies in the new cells' bounding box.
            cells = np.asarray(rest_cells(letter, place.new_rotation))
            assert np.all(np.asarray(place.place_tcp) >= cells.min(axis=0)) and np.all(
                np.asarray(place.place_tcp)[:2] <= cells.max(axis=0)[:2] + 1)


def test_orientations_resting_only_in_unstable_classes_are_not_graspable():
    cube = [(x, y, z) for x in range(3) for y in range(3) for z in range(3)]
    for letter in PIECE_LETTERS:
        for p in placements(letter, cube):
            stable = bool(target_classes(letter, p.orientation) & set(stable_classes(letter)))
            if not stable:
                assert not graspable(p, [])


def _placement(letter, cells):
    cube = [(x, y, z) for x in range(3) for y in range(3) for z in range(3)]
    return next(p for p in placements(letter, cube) if set(p.cells) == set(cells))


def test_placed_cube_beside_the_contact_face_blocks_that_grasp_only():
    # V flat at the far corner: cells (1,1,0) (2,1,0) (1,2,0). A cube at (0,1,0) sits where the left finger
    # of the x-closing grasp on row y=1 must go.
    p = _placement("V", [(1, 1, 0), (2, 1, 0), (1, 2, 0)])
    free = insertion_grasps("V", p.orientation, p.anchor, [])
    blocked = insertion_grasps("V", p.orientation, p.anchor, [(0, 1, 0)])
    assert len(blocked) < len(free)
    lost = set(free) - set(blocked)
    assert lost and all(g.axis == 0 and g.tcp[1] == 0.5 for g in lost)  # row y = 1 in the anchor's frame
    far = insertion_grasps("V", p.orientation, p.anchor, [(0, 0, 0)])  # diagonal: no finger goes there
    assert set(far) == set(free)


def test_fixture_blocks_centred_bottom_layer_fingers_but_not_raised_ones_or_one_layer_up():
    p0 = _placement("V", [(0, 0, 0), (1, 0, 0), (0, 1, 0)])
    grasps0 = insertion_grasps("V", p0.orientation, p0.anchor, [])
    row0 = [g for g in grasps0 if g.axis == 0 and g.tcp[1] == 0.5]
    assert row0 and all(g.tcp[2] > 0.5 for g in row0)  # only raised pads: centred ones hit the fixture
    tip = min(g.tcp[2] for g in row0) * CUBE - RG2.pad_length / 2
    assert tip > DEFAULT_LAYOUT.fixture_height
    p1 = _placement("V", [(0, 0, 1), (1, 0, 1), (0, 1, 1)])
    below = [(x, y, 0) for x in range(3) for y in range(3)]
    grasps1 = insertion_grasps("V", p1.orientation, p1.anchor, below)
    assert any(g.axis == 0 and g.tcp[1] == 0.5 for g in grasps1)


def test_last_cube_into_a_full_layer_has_no_room_for_fingers():
    # Filling a one-cube hole inside a complete layer: no finger fits beside it.
    placed = [(x, y, 0) for x in range(3) for y in range(3) if (x, y) != (1, 1)]
    p = _placement("L", [(1, 1, 0), (1, 1, 1), (1, 1, 2), (2, 1, 2)])  # L standing in the hole
    if p is not None:
        assert insertion_grasps("L", p.orientation, p.anchor, placed) == () or all(
            g.tcp[2] >= 1.5 for g in insertion_grasps("L", p.orientation, p.anchor, placed))


def test_cached_graspable_agrees_with_the_full_check_on_random_assemblies():
    import random

    rng = random.Random(3)
    cube = [(x, y, z) for x in range(3) for y in range(3) for z in range(3)]
    for letter in PIECE_LETTERS:
        options = placements(letter, cube)
        for _ in range(6):
            placed = [c for c in cube if rng.random() < 0.4]
            for p in options[:: max(1, len(options) // 12)]:
                free = [c for c in placed if c not in p.cells]
                full = bool(insertion_grasps(letter, p.orientation, p.anchor, free))
                assert graspable(p, free) == full


def test_batched_mask_predicate_matches_graspable():
    from skills.motion.mask_predicate import robot_grasp_predicate
    from world_model.puzzle.action_space import INSIDE_ACTIONS, N_ACTIONS, action_placement, cells_mask

    layer0 = [(x, y, 0) for x in range(3) for y in range(3)]
    masks = np.array([0, cells_mask(layer0), cells_mask(layer0[:4])], dtype=np.int64)
    out = robot_grasp_predicate(masks)
    assert out.shape == (3, N_ACTIONS) and out.dtype == bool
    assert not out[:, ~np.isin(np.arange(N_ACTIONS), INSIDE_ACTIONS)].any()
    for row, occupied in zip(out, (set(), set(layer0), set(layer0[:4])), strict=True):
        for action in INSIDE_ACTIONS[::23]:
            p = action_placement(int(action))
            expected = not (set(p.cells) & occupied) and graspable(p, sorted(occupied))
            assert row[action] == expected
    assert out[0].sum() > out[1].sum() > 0  # a full bottom layer leaves only upper placements
