"""A resting piece whose detection jumps out of its track is looked at again before the new pose is trusted
(cube seed 81059: one capture's 1-2 cm pose error restarted six tracks and misaligned three later placements;
81144: a top view read an upright V mirrored, the oblique of the second look did not)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from skills.nodes.cell import PieceObservation
from skills.nodes.look import jumped_letters, update_estimates
from skills.perception.fusion import model_centres
from skills.perception.rigid import apply, make_transform, rotation_z
from trees.wiring import build_run, execute
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.state import PieceLocation, PiecesSection

MISSION = Path(__file__).with_name("look_twice.yaml")
S = DEFAULT_LAYOUT.cube_size
COV = np.diag([0.0007**2] * 3 + [np.radians(0.8) ** 2] * 3)
JUMP = np.array([0.015, 0.0, 0.0])


def _observation(letter: str, pose: np.ndarray) -> PieceObservation:
    return PieceObservation(letter, apply(pose, model_centres(letter, S)), COV, S)


def test_only_a_resting_track_that_gates_the_detection_out_has_jumped():
    pose = make_transform(rotation_z(0.3), [0.30, 0.30, 0.0125])
    pieces = PiecesSection()
    update_estimates(pieces, [_observation("L", pose), _observation("T", pose @ make_transform(np.eye(3), [0.1, 0, 0]))],
                     0.0, ("L", "T"))
    moved = [_observation("L", make_transform(np.eye(3), JUMP) @ pose),
             _observation("T", pose @ make_transform(np.eye(3), [0.1, 0.0005, 0]))]
    assert jumped_letters(pieces, moved, 1.0) == ("L",)
    pieces.estimates["L"] = replace(pieces.estimates["L"], location=PieceLocation.IN_GRIPPER)
    assert jumped_letters(pieces, moved, 1.0) == ()  # not resting: a new detection simply starts its track
    assert jumped_letters(PiecesSection(), moved, 1.0) == ()


def _looks_with_a_jump(monkeypatch, tmp_path, noise_only: bool, confirm: bool = True):
    """Run both looks on seed 11, the first piece seen moved by JUMP in the second look's readings: in every one
    (the piece moved) or only in those of its first pass over its views (a noisy capture). The estimates after
    the second look, after the first, and the jumped letter."""
    import skills.nodes.perceive as perceive

    mission = MISSION
    if not confirm:
        mission = tmp_path / MISSION.name
        mission.write_text(MISSION.read_text().replace("first_look_obliques: false", "first_look_obliques: false, "
                                                                                     "confirm: false"))
    run = build_run(mission, overrides={"log_path": None})
    run.backend.camera._mounting = run.backend.ground_truth().camera_mounting.copy()  # no calibration here
    state: dict = {"looks": 0, "passes": 0, "letter": None, "after_first": None}
    start = perceive.Perceive.on_start

    def counted_start(self):
        state["looks"] += 1
        if state["looks"] == 2:
            state["after_first"] = {k: e.cube_centres.copy() for k, e in run.world.pieces.estimates.items()}
        return start(self)

    after_capture = perceive.Perceive.after_capture

    def counted_pass(self, views):
        try:
            return after_capture(self, views)
        finally:
            state["passes"] += state["looks"] == 2

    observer = type(run.cell.observer)
    real = observer.observe

    def shifted(self, views, letters, **kwargs):
        found = real(self, views, letters, **kwargs)
        if state["looks"] < 2:
            return found
        state["letter"] = state["letter"] or found[0].letter
        moved = state["passes"] == 0 or not noise_only
        return [replace(o, cube_centres=o.cube_centres + JUMP) if moved and o.letter == state["letter"] else o
                for o in found]

    monkeypatch.setattr(perceive.Perceive, "on_start", counted_start)
    monkeypatch.setattr(perceive.Perceive, "after_capture", counted_pass)
    monkeypatch.setattr(observer, "observe", shifted)
    report = execute(run)
    assert report.success, [f.message for f in run.world.failures.history]
    assert state["looks"] == 2 and state["passes"] == (2 if confirm else 1)
    return run.world.pieces.estimates, state["after_first"], state["letter"]


def _moved_by(estimates, before, letter) -> float:
    return float(np.max(np.linalg.norm(estimates[letter].cube_centres - before[letter], axis=1)))


def test_a_jump_in_one_reading_is_looked_at_again_and_dropped(monkeypatch, tmp_path):
    estimates, before, letter = _looks_with_a_jump(monkeypatch, tmp_path, noise_only=True)
    assert _moved_by(estimates, before, letter) < 0.002


def test_without_the_second_look_one_noisy_reading_moves_the_estimate(monkeypatch, tmp_path):
    estimates, before, letter = _looks_with_a_jump(monkeypatch, tmp_path, noise_only=True, confirm=False)
    assert abs(_moved_by(estimates, before, letter) - np.linalg.norm(JUMP)) < 0.002


@pytest.mark.parametrize("confirm", [True, False])
def test_a_piece_seen_moved_twice_is_tracked_at_its_new_place(monkeypatch, tmp_path, confirm):
    estimates, before, letter = _looks_with_a_jump(monkeypatch, tmp_path, noise_only=False, confirm=confirm)
    assert abs(_moved_by(estimates, before, letter) - np.linalg.norm(JUMP)) < 0.002
