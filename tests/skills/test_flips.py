"""Flips on the regrasp stand: where the set-down puts the piece, how a flip maps the cells, the flip chains the
choosers and PlanGrasp share, and that the planned poses move the real cubes where the geometry says."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.sim.layouts import stable_rotations
from skills.motion.grasps import boxes_overlap, world_boxes
from skills.motion.regrasp import class_graph
from skills.motion.stand import SUPPORT_MARGIN, gripper_boxes, stand_set_down
from skills.nodes.flips import (
    FLIP_RELEASE_GAP,
    flip_pick_tcp,
    flip_set_down_tcp,
    reachable_rests,
    stand_flips,
    transfer_chains,
)
from skills.nodes.geometry import RestingGrid, has_transfer, resting_grid
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.figure import CUBE as CUBE_FIGURE
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.placements import placements
from world_model.puzzle.rotations import ROTATIONS, normalize, rotate

S = DEFAULT_LAYOUT.cube_size
STAND = DEFAULT_LAYOUT.regrasp_stand
rests = st.sampled_from(PIECE_LETTERS).flatmap(
    lambda k: st.tuples(st.just(k), st.sampled_from(stable_rotations(k))))


def rest_of(letter: str, rotation: int) -> tuple:
    return normalize(rotate(piece_by_name(letter).cells, ROTATIONS[rotation]))


@settings(max_examples=30)
@given(rests)
def test_every_flip_rests_on_the_stand_with_the_gripper_beside_it(rest):
    cells = rest_of(*rest)
    flips = stand_flips(cells, S, STAND)
    assert flips  # every stable rest has a flip
    for flip in flips:
        centres = flip.centres
        assert abs(centres[:, 2].min() - S / 2) < 1e-9  # the lowest cubes sit on the top face
        com = centres[:, :2].mean(axis=0)
        assert np.all(np.abs(com) <= np.asarray(STAND.size) / 2 - SUPPORT_MARGIN + 1e-9)
        boxes = world_boxes(gripper_boxes(flip.run.width + 2 * FLIP_RELEASE_GAP), flip.tool, flip.tcp)
        stand_box = np.array([[[-STAND.size[0] / 2, -STAND.size[1] / 2, -STAND.height], [STAND.size[0] / 2,
                                                                                          STAND.size[1] / 2, 0.0]]])
        assert not boxes_overlap(boxes, stand_box)
        assert boxes[:, 0, 2].min() > -STAND.height  # nothing reaches the table
        # The tool is horizontal and the piece turned a quarter turn about the closing axis.
        assert abs(flip.tool[2, 2]) < 1e-9
        turn = flip.turn
        assert abs(np.trace(turn) - 1.0) < 1e-9 and turn[flip.run.axis, flip.run.axis] == 1
        assert normalize(np.rint(np.asarray(cells) @ turn.T).astype(int)) == flip.cells
        assert normalize(np.rint((centres - centres.min(axis=0)) / S).astype(int)) == flip.cells


@settings(max_examples=15)
@given(rests)
def test_flips_reach_the_classes_the_regrasp_graph_says(rest):
    # The skills' cell flips and the motion planner's tilted places agree on which rest classes follow.
    letter, rotation = rest
    down = tuple(int(v) for v in ROTATIONS[rotation].T @ np.array([0, 0, -1]))
    graph = dict(class_graph(letter))
    if down not in graph:
        return
    cells = rest_of(letter, rotation)
    by_cells = {}
    for r in range(24):
        by_cells.setdefault(rest_of(letter, r), set()).add(tuple(int(v) for v in ROTATIONS[r].T @ np.array([0, 0, -1])))
    reached = set().union(*(by_cells[f.cells] for f in stand_flips(cells, S, STAND))) - {down}
    expected = {k for k, _ in graph[down]}
    assert expected <= reached | {down}


def test_a_piece_balanced_on_one_cube_is_refused():
    # V "corner up": one cube on the stand, its centre of mass 4.2 mm inside that cube's edge (< 5 mm).
    centres = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, S], [S, 0.0, S]])
    tool = np.diag([1.0, -1.0, -1.0])
    assert stand_set_down(centres - centres[1], tool, 0.05, S, STAND) is None


@settings(max_examples=20)
@given(rests, st.data())
def test_two_flips_reach_every_placement_of_the_cube_the_rest_classes_allow(rest, data):
    letter, rotation = rest
    grid = RestingGrid(0.0, np.zeros(3), rest_of(letter, rotation), S)
    target = data.draw(st.sampled_from([p for p in placements(letter, CUBE_FIGURE.cells) if min(c[2] for c in p.cells) == 0]))
    chains = transfer_chains(grid.cells, target.cells, frozenset(), DEFAULT_LAYOUT)
    if chains and chains[0] == ():
        assert has_transfer(grid, target.cells, frozenset(), DEFAULT_LAYOUT)
    for chain in chains:
        assert 1 <= len(chain) <= 2 or chain == ()
        if chain:
            end = chain[-1].cells
            assert has_transfer(RestingGrid(0.0, np.zeros(3), end, S), target.cells, frozenset(), DEFAULT_LAYOUT)
            assert end in reachable_rests(grid.cells, DEFAULT_LAYOUT)


@given(rests, st.floats(-math.pi, math.pi), st.integers(0, 3))
def test_planned_poses_move_the_cubes_where_the_flip_puts_them(rest, yaw, k):
    letter, rotation = rest
    cells = np.array(piece_by_name(letter).cells, dtype=float)
    c, s = math.cos(yaw), math.sin(yaw)
    turn_z = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    centres = (cells @ ROTATIONS[rotation].T.astype(float)) * S
    centres = centres - centres.min(axis=0) + np.array([0.0, 0.0, S / 2])
    centres = centres @ turn_z.T + np.array([0.3, 0.3, 0.0])
    grid = resting_grid(centres, S, 0.0)
    flips = stand_flips(grid.cells, S, STAND)
    flip = flips[len(flips) // 2]
    pick = flip_pick_tcp(grid, flip)
    set_down = flip_set_down_tcp(flip, STAND, 0.0, k * math.pi / 2)
    move = set_down @ np.linalg.inv(pick)
    landed = centres @ move[:3, :3].T + move[:3, 3]
    ck, sk = math.cos(k * math.pi / 2), math.sin(k * math.pi / 2)
    expected = flip.centres @ np.array([[ck, -sk, 0], [sk, ck, 0], [0, 0, 1]]).T + np.array(
        [STAND.center[0], STAND.center[1], STAND.height])
    np.testing.assert_allclose(landed, expected, atol=1e-6)
    np.testing.assert_allclose(pick[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)  # the pick is top-down
