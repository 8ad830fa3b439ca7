"""A look that starts with the gripper low beside the assembly first rises straight up, so the move to the view
does not sweep the fingers through the placed pieces (cube seed 10038: after a take-out cut short, the first
view's joint move knocked P out of the assembly)."""

from pathlib import Path

import mujoco
import numpy as np

from skills.nodes.geometry import top_down_pose
from trees.wiring import build_run, execute

MISSION = Path(__file__).with_name("look_from_low.yaml")


def _look_from(tcp):
    """The TCP path (m) of one Perceive pass that starts with the arm at `tcp`, and the run's report."""
    run = build_run(MISSION, overrides={"log_path": None})
    cell, world = run.cell, run.backend.world
    run.backend.camera._mounting = run.backend.ground_truth().camera_mounting.copy()  # no calibration here
    home = cell.arm.joint_positions()
    solutions = cell.kin().ik(tcp, reference_q=home)
    assert solutions
    world.data.qpos[world.arm_qpos_adr] = min(solutions, key=lambda s: float(np.linalg.norm(s.q - home))).q
    world.data.qvel[world.arm_dof_adr] = 0.0
    mujoco.mj_forward(world.model, world.data)
    path = []
    hooked = run.before_tick

    def record(dt):
        hooked(dt)
        path.append(cell.kin().fk(cell.arm.joint_positions())[:3, 3].copy())

    run.before_tick = record
    report = execute(run)
    assert report.success, [f.message for f in run.world.failures.history]
    return np.array(path), cell


def test_a_look_from_low_down_rises_straight_up_first():
    layout = build_run(MISSION, overrides={"log_path": None}).cell.layout
    start = np.array([*layout.cell_center((1, 1, 0))[:2], layout.table_height + 0.045])
    start[0] -= 0.06  # beside the assembly's -x side, fingertips 2 cm above the table
    path, cell = _look_from(top_down_pose(start, 0.0))
    clear_z = layout.table_height + cell.motion.transport_height
    rising = path[: int(np.argmax(path[:, 2] >= clear_z - 0.011))]
    assert len(rising) > 5
    assert np.max(np.linalg.norm(rising[:, :2] - start[:2], axis=1)) < 0.003
    assert path[-1][2] > clear_z  # and it went on to its view


def test_a_look_from_a_tilted_pose_goes_straight_to_its_view():
    # A calibration view ends with the tool tilted; risen straight up from there, the first view was out of
    # reach without a singularity crossing (trial seeds 20013, 20016). Only grasp-like poses rise first.
    layout = build_run(MISSION, overrides={"log_path": None}).cell.layout
    start = np.array([0.30, -0.30, layout.table_height + 0.10])
    tilt = top_down_pose(start, 0.0) @ np.array([[1, 0, 0, 0], [0, np.cos(0.8), -np.sin(0.8), 0],
                                                  [0, np.sin(0.8), np.cos(0.8), 0], [0, 0, 0, 1]])
    path, cell = _look_from(tilt)
    clear_z = layout.table_height + cell.motion.transport_height
    below = path[path[:, 2] < clear_z - 0.011]
    assert np.max(np.linalg.norm(below[:, :2] - start[:2], axis=1)) > 0.01  # no straight rise: it moved across
