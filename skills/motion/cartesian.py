"""Straight-line Cartesian moves (approach, descent, retreat): TCP poses at <= 5 mm / 1 deg steps, each
solved on the same IK branch as the one before, so the arm follows the line without flipping."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from world_model.robot.kinematics import M0609Kinematics, rotation_angle, solution_space, solution_spaces

LINEAR_STEP = 0.005
ANGULAR_STEP = math.radians(1.0)
# Joints may not move more than this between two 5 mm waypoints: more means the line passes a singularity.
MAX_JOINT_STEP = math.radians(6.0)


@dataclass(frozen=True, slots=True)
class CartesianPath:
    """Joint solutions along a straight TCP line; `ok` False with a reason when the line cannot be followed."""

    poses: tuple[np.ndarray, ...]
    joints: np.ndarray
    ok: bool
    reason: str = ""


def interpolate_poses(start: np.ndarray, end: np.ndarray, linear_step: float = LINEAR_STEP,
                      angular_step: float = ANGULAR_STEP) -> list[np.ndarray]:
    """Poses on the straight line from start to end (slerp for the rotation), endpoints included."""
    distance = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
    angle = rotation_angle(start[:3, :3].T @ end[:3, :3])
    n = max(1, int(math.ceil(max(distance / linear_step, angle / angular_step))))
    fractions = np.linspace(0.0, 1.0, n + 1)
    if angle < 1e-12:  # a pure translation (every approach, descent and retreat here): no slerp needed
        rotations = np.repeat(start[None, :3, :3], n + 1, axis=0)
    else:
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([start[:3, :3], end[:3, :3]])))
        rotations = slerp(fractions).as_matrix()
    poses = []
    for f, r in zip(fractions, rotations, strict=True):
        pose = np.eye(4)
        pose[:3, :3] = r
        pose[:3, 3] = (1 - f) * start[:3, 3] + f * end[:3, 3]
        poses.append(pose)
    return poses


def straight_line(kin: M0609Kinematics, q_start: np.ndarray, end: np.ndarray, tol: float = 1e-6) -> CartesianPath:
    """Follow the TCP line from FK(q_start) to `end` on q_start's IK branch, within the software limits."""
    q_start = np.asarray(q_start, dtype=float)
    poses = interpolate_poses(kin.fk(q_start), end)
    joints = [q_start]
    no_ik = None
    for k, pose in enumerate(poses[1:], start=1):
        # Equal steps along the line: the linear extrapolation of the last two solutions is ~1e-8 off after one
        # solver step, where the last solution alone needs two.
        seed = joints[-1] if k == 1 else 2.0 * joints[-1] - joints[-2]
        q, pos_err, rot_err = kin.refine(pose, seed)
        if pos_err > tol or rot_err > tol:
            no_ik = k
            break
        joints.append(q)
    # Limits, branch and joint steps for every solved waypoint at once; the first failing one is reported
    # (in the order a waypoint-by-waypoint check would find it).
    qs = np.array(joints)
    lo, hi = kin.limits.soft_lower, kin.limits.soft_upper
    outside = np.any((qs[1:] < lo - 1e-7) | (qs[1:] > hi + 1e-7), axis=1)
    steps = np.max(np.abs(np.diff(qs, axis=0)), axis=1)
    jumped = (steps > MAX_JOINT_STEP) | (solution_spaces(qs[1:]) != solution_space(q_start))
    bad = np.nonzero(outside | jumped)[0]
    if len(bad):
        k = int(bad[0]) + 1
        if outside[k - 1]:
            return CartesianPath(tuple(poses), qs[:k], False, f"joint limit at waypoint {k}")
        return CartesianPath(tuple(poses), qs[:k], False,
                             f"branch change at waypoint {k} (joint step {math.degrees(steps[k - 1]):.1f} deg)")
    if no_ik is not None:
        return CartesianPath(tuple(poses), qs, False, f"no IK at waypoint {no_ik} of {len(poses) - 1}")
    return CartesianPath(tuple(poses), qs, True)
