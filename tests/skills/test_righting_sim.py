"""Righting in the simulator: a B laid at 45 deg on the table (as seed 50262's take-out left it) and a dead end
booked, one Recover grips it across its level axis with the tool turned by the tilt and sets it down square,
where the world model books it."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from skills.nodes.righting import tilt_deg
from skills.perception.fusion import pose_from_centres
from trees.wiring import build_run, execute
from world_model.failures import Failure, FailureCategory
from world_model.puzzle.pieces import piece_by_name

MISSION = Path(__file__).with_name("right_tilted.yaml")
# Seed 50262's estimate of B at its dead end (m); only its orientation is used.
B_50262 = np.array([[247.6, 267.4, 8.7], [247.8, 285.2, 26.2], [248.2, 302.8, 8.4], [273.2, 302.4, 8.6]]) / 1000


def _lay_tilted(backend, letter: str, rotation: np.ndarray) -> None:
    """Turn `letter` in the simulator to `rotation` where it lies, its lowest corner just over the table."""
    truth = backend.ground_truth()
    size = truth.domain.pieces[letter].cube_size
    pose = truth.piece_poses[letter]
    cells = np.array(piece_by_name(letter).cells, dtype=float) * size
    turned = cells @ rotation.T
    xy = (cells @ pose[:3, :3].T + pose[:3, 3]).mean(axis=0)[:2] - turned.mean(axis=0)[:2]
    z = truth.table_z + size / 2 * np.sum(np.abs(rotation[2])) + 0.0005 - turned[:, 2].min()
    adr, dadr = backend._piece_qadr[letter], backend._piece_dadr[letter]
    qpos = backend.world.data.qpos
    qpos[adr:adr + 3] = (xy[0], xy[1], z)
    x, y, zq, w = Rotation.from_matrix(rotation).as_quat()
    qpos[adr + 3:adr + 7] = (w, x, y, zq)
    backend.world.data.qvel[dadr:dadr + 6] = 0.0
    mujoco.mj_forward(backend.world.model, backend.world.data)


def _b_tilted_at_a_dead_end():
    """A run with B laid as seed 50262's B and a dead end booked, for one Recover to right it."""
    run = build_run(MISSION, seed=3, overrides={"log_path": None})  # a layout whose top view sees all seven
    run.backend.camera._mounting = run.backend.ground_truth().camera_mounting.copy()  # calibration: its own test
    _lay_tilted(run.backend, "B", pose_from_centres("B", B_50262, 0.025)[:3, :3])
    run.world.failures.record(Failure(0.0, FailureCategory.SEQUENCE, "no_legal_placement", "test", "no build order"))
    return run


def test_one_recover_rights_a_b_lying_at_45_deg_and_books_it_square():
    run = _b_tilted_at_a_dead_end()
    report = execute(run)
    assert report.success, report.summary()
    assert [remedy for _, _, remedy in run.world.failures.remedies] == ["right_piece"]
    truth = run.backend.ground_truth()
    pose = truth.piece_poses["B"]
    assert np.degrees(np.arccos(np.max(np.abs(pose[2, :3])))) < 3.0
    booked = run.world.pieces.estimates["B"].cube_centres
    assert tilt_deg("B", booked, 0.025) < 1.0
    cells = np.array(piece_by_name("B").cells, dtype=float) * truth.domain.pieces["B"].cube_size
    true = cells @ pose[:3, :3].T + pose[:3, 3]
    assert np.linalg.norm(booked[:, None] - true[None], axis=2).min(axis=1).max() < 0.01
    run.backend.close()


def test_a_righting_clear_only_at_zero_margin_is_still_made(monkeypatch):
    # Seed 72000: A tilted 45 deg beside L had one righting, whose open gripper kept less than the pick's 2 mm
    # piece margin but touched nothing; refused three times, the run gave up. Here every pick fails the margin.
    import skills.nodes.recover as recover
    from skills.nodes.flip_plan import PICK_PIECE_MARGIN

    real = recover.pick_is_clear
    monkeypatch.setattr(recover, "pick_is_clear", lambda *args, piece_margin=PICK_PIECE_MARGIN: piece_margin == 0.0
                        and real(*args, piece_margin=piece_margin))
    run = _b_tilted_at_a_dead_end()
    report = execute(run)
    assert report.success, report.summary()
    assert [remedy for _, _, remedy in run.world.failures.remedies] == ["right_piece"]
    pose = run.backend.ground_truth().piece_poses["B"]
    assert np.degrees(np.arccos(np.max(np.abs(pose[2, :3])))) < 3.0
    run.backend.close()
