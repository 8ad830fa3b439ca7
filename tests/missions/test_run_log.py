"""The run log of a wired mission: one place_one run with one injected fault, then the MCAP file is read back
with logs.reader and `soma logs world` to check that the wiring fed every channel it owns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from logs.reader import open_log
from trees.cli.main import main as soma
from trees.wiring import build_run, execute
from world_model.robot.kinematics import URDF_PATH, M0609Kinematics

MISSION = Path(__file__).with_name("place_one.yaml")
FAULT = {"fault": "failed_grasp", "when": {"event": "grip", "count": 1}}


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("run_log") / "place_one.mcap"
    run = build_run(MISSION, overrides={"faults": [FAULT], "log_path": str(path)})
    report = execute(run)
    # Whether the piece goes in is the skills' business; these tests check that the log mirrors the run.
    return path, report, run


def test_log_has_the_robot_the_world_and_the_plans(logged_run):
    path, report, run = logged_run
    with open_log(path) as log:
        counts = {c.topic: c.count for c in log.channels}
        assert counts["/robot_description"] == 1
        assert counts["/tf_static"] == 1
        # /tf at the logger's 20 Hz over the sim time (piece frames from the snapshots come on top).
        assert counts["/tf"] >= 0.8 * 20 * report.robot_time
        assert counts["/soma/world"] >= 2
        assert counts["/assembly/markers"] >= 1 + bool(run.world.assembly.placed)  # the empty one, then on change
        assert counts["/soma/grasp_plan"] >= 1
        # Frames only when the skills captured one: camera_info goes with every logged frame.
        assert 1 <= counts["/camera/color/camera_info"] <= report.robot_time * 1.0 + 1
        urdf = next(d.msg for d in log.messages("/robot_description"))
        assert urdf.data == URDF_PATH.read_text(encoding="utf-8")
        plans = log.grasp_plans()
        assert {p.piece for _, p in plans} <= set(run.world.pieces.estimates)
        assert all(len(p.waypoints) == 2 and len(p.waypoints[0]) == 6 for _, p in plans)
        tf_children = set()
        for decoded in log.messages("/tf", start=1.0, end=2.0):
            tf_children |= {t.child_frame_id for t in decoded.msg.transforms}
        assert {"link_1", "link_6", "rg2_finger_left"} <= tf_children
        static = {t.child_frame_id for d in log.messages("/tf_static") for t in d.msg.transforms}
        assert {"tcp", "camera_color_optical_frame"} <= static
        _assert_tf_chain_matches_fk(log)
        end, snapshot = log.world_at(log.duration)
        assert [p.piece for p in snapshot.placed] == [p.letter for p in run.world.assembly.placed]
        assert snapshot.pieces and all(len(p.covariance) == 36 for p in snapshot.pieces)


def _assert_tf_chain_matches_fk(log):
    """Composing the logged /tf chain base_link -> tcp gives the FK of the joint state logged at that time."""
    names, times, positions = log.joint_states()
    static = {t.child_frame_id: t for d in log.messages("/tf_static") for t in d.msg.transforms}
    for decoded in log.messages("/tf", start=3.0, end=6.0):
        frames = {t.child_frame_id: t for t in decoded.msg.transforms}
        if "link_6" in frames:
            break
    frames.update(static)
    q = np.array(positions[times.index(decoded.time)])
    pose, child = np.eye(4), "tcp"
    while child in frames:
        t = frames[child].transform
        step = np.eye(4)
        step[:3, :3] = Rotation.from_quat([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w]).as_matrix()
        step[:3, 3] = [t.translation.x, t.translation.y, t.translation.z]
        pose = step @ pose
        child = frames[child].header.frame_id
    assert child == "base_link"
    np.testing.assert_allclose(pose, M0609Kinematics().fk(q), atol=1e-6)


def test_log_has_the_fault_and_the_failures(logged_run):
    path, report, run = logged_run
    with open_log(path) as log:
        assert [f.fault for f in log.faults()] == ["failed_grasp"]
        logged = [(f.time, f"{f.category.value}/{f.kind}", f.message) for f in log.failures()]
        # Every failure the run classified is in the log, in order (the skills decide which ones occur).
        assert logged == [(pytest.approx(f.time, abs=1e-6), f"{f.category.value}/{f.kind}", f.message)
                          for f in run.world.failures.history]
        assert "grasp/miss" in [kind for _, kind, _ in logged]  # the injected failed grasp


def test_soma_logs_world_shows_the_placed_piece(logged_run, capsys):
    path, _, run = logged_run
    with open_log(path) as log:
        end = log.duration
    assert soma(["logs", "world", str(path), "--at", f"{end:.3f}"]) == 0
    out = capsys.readouterr().out
    placed = ", ".join(p.letter for p in run.world.assembly.placed) or "none"
    assert f"placed: {placed}" in out
