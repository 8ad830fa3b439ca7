"""The first look takes an oblique view as well, even when the top view explains every piece: from straight
above, a B standing on two cubes showed three of them and was fitted as a V (its segment had no B hypothesis),
the real V then went to B with a phantom cube, and the first pick carried B for a flip planned for V; it
landed 45 deg tilted on the stand and the run ended in a dead end (cube seeds 40177, 40295)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from trees.wiring import build_run, execute
from world_model.puzzle.pieces import piece_by_name

MISSION = Path(__file__).with_name("perceive_only.yaml")


class _FirstGrasp(Exception):
    pass


def _views_of_one_look(first_look_obliques: bool) -> int:
    run = build_run(MISSION, seed=3, overrides={"log_path": None})  # a layout whose top view sees all seven
    # Skip the calibration (its own test): the camera reports its true mounting here.
    run.backend.camera._mounting = run.backend.ground_truth().camera_mounting.copy()
    look = next(n for n in run.mission.tree if n.type_name == "Perceive")
    look.params["first_look_obliques"] = first_look_obliques
    report = execute(run)
    assert report.success, report.summary()
    assert len(run.world.pieces.estimates) == 7  # every piece seen either way
    return len(look.views)


def test_the_first_look_adds_an_oblique_view():
    assert _views_of_one_look(True) == _views_of_one_look(False) + 1


def test_seed_40177s_first_look_knows_b_from_v():
    run = build_run("trees/missions/assemble_cube.yaml", 40177, {"log_path": None})
    before = run.before_tick

    def stop_at_the_first_grasp(dt):
        before(dt)
        if run.world.plan.grasp is not None:
            raise _FirstGrasp

    run.before_tick = stop_at_the_first_grasp
    try:
        execute(run)
    except _FirstGrasp:
        pass
    truth = run.backend.ground_truth()
    for letter in "BV":
        size = truth.domain.pieces[letter].cube_size
        pose = truth.piece_poses[letter]
        true = (np.array(piece_by_name(letter).cells, dtype=float) * size) @ pose[:3, :3].T + pose[:3, 3]
        estimate = np.asarray(run.world.pieces.estimates[letter].cube_centres)
        worst = np.linalg.norm(estimate[:, None] - true[None], axis=2).min(axis=1).max()
        assert worst < 0.004, (letter, worst)
    run.backend.close()
