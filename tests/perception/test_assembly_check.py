"""Whole-assembly verification on rendered frames (the Verify skill's two views: top and one oblique): every
placed piece is checked, so an earlier piece knocked out of its cells after its own check is noticed."""

import numpy as np
import pytest
from scene_render import (
    PALETTE,
    PlacedPiece,
    Scene,
    SceneRenderer,
    look_at,
    placed_pose,
    random_partial_assembly,
)

from skills.perception.rigid import make_transform
from skills.perception.verification import check_assembly
from world_model.cell_layout import DEFAULT_LAYOUT

CENTRE = np.array([*DEFAULT_LAYOUT.cell_center((1, 1, 1))[:2], 0.0])


def verify_views(pieces, seed):
    """A top view and an oblique view from the robot's side (azimuth 210 deg, 35 deg tilt), as Verify takes."""
    rng = np.random.default_rng(seed)
    a, tilt, distance = np.radians(210.0), np.radians(35.0), 0.45
    eye = CENTRE + [distance * np.sin(tilt) * np.cos(a), distance * np.sin(tilt) * np.sin(a), distance * np.cos(tilt)]
    renderer = SceneRenderer(Scene(pieces))
    try:
        return [renderer.view(look_at(CENTRE + [0, 0, 0.45], CENTRE), rng), renderer.view(look_at(eye, CENTRE), rng)]
    finally:
        renderer.close()


def build(plan, moved: dict[int, np.ndarray] | None = None):
    """The pieces of `plan` where planned, except those in `moved` (index -> true pose)."""
    moved = moved or {}
    return [PlacedPiece(letter, moved.get(k, placed_pose(letter, o, a)), PALETTE[letter])
            for k, (letter, o, a) in enumerate(plan)]


def planned(plan):
    return [(letter, placed_pose(letter, o, a)) for letter, o, a in plan]


def flagged(checks):
    """Letters a Verify with its default thresholds reports as off their cells."""
    return {c.letter for c in checks if c.out_of_place(0.006)}


@pytest.mark.parametrize("seed", [1, 4])
def test_a_correct_assembly_has_every_piece_in_its_cells(seed):
    plan = random_partial_assembly(np.random.default_rng(seed), 4)
    checks = check_assembly(verify_views(build(plan), seed), planned(plan))
    assert [c.letter for c in checks] == [p[0] for p in plan]
    assert flagged(checks) == set()
    fitted = [c.worst_cube_error for c in checks if c.worst_cube_error is not None]
    assert len(fitted) >= 2 and max(fitted) < 0.003


def test_an_earlier_piece_pushed_aside_is_found_and_measured():
    plan = random_partial_assembly(np.random.default_rng(4), 4)
    push = make_transform(np.eye(3), [0.008, 0.0, 0.0])
    # The third piece placed (on the second level) was pushed 8 mm outwards after it was verified.
    checks = check_assembly(verify_views(build(plan, {2: push @ placed_pose(*plan[2])}), 4), planned(plan))
    assert flagged(checks) == {plan[2][0]}
    assert checks[2].worst_cube_error is not None and abs(checks[2].worst_cube_error - 0.008) < 0.0015


def test_an_earlier_piece_knocked_out_of_the_assembly_is_seen_through():
    plan = random_partial_assembly(np.random.default_rng(1), 3)
    gone = make_transform(np.eye(3), [0.0, 0.25, 0.0])  # knocked off onto the table, far from its cells
    index = 1
    checks = check_assembly(verify_views(build(plan, {index: gone @ placed_pose(*plan[index])}), 1), planned(plan))
    assert flagged(checks) == {plan[index][0]}
    assert checks[index].worst_cube_error is None and checks[index].seen_through_fraction > 0.7
