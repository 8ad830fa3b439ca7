"""A non-blocking executor for a list of motion steps (joint move, straight line, open, grip, dwell), used by
the stateful skills: one `poll(now)` per tick starts or checks the current step and never waits.

Every step checks the gripper when the piece should be held, and `halt()` stops the arm (the gripper holds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from drivers.interfaces import (
    ArmTimeoutError,
    DriverError,
    IKError,
    JointTrajectory,
    MotionStatus,
    OperatorStopError,
)
from skills.motion.cartesian import interpolate_poses, straight_line
from skills.motion.singularity_guard import violations
from skills.motion.trajectory import time_parameterize
from skills.nodes.cell import Cell
from world_model.robot.kinematics import solution_space

LOST_GRIP_POLLS = 8  # consecutive polls without a detected object before a held piece counts as lost
StepKind = Literal["joint", "line", "open", "grip", "dwell"]


@dataclass(frozen=True)
class Step:
    """One motion step: a TCP target for joint/line moves, a width/force for the gripper, or a dwell time.
    `held` says whether the piece must be in the gripper when the step ends (None: do not check)."""

    name: str
    kind: StepKind
    tcp: np.ndarray | None = None
    joints: np.ndarray | None = None
    width: float = 0.0
    force: float = 0.0
    seconds: float = 0.0
    speed: float = 0.0
    held: bool | None = None
    any_closing_direction: bool = True  # a grasp may close either way; a camera view may not


@dataclass(frozen=True, slots=True)
class StepFailure:
    """Why a step failed: a symptom code of skills.recovery, and a message."""

    code: str
    message: str


def driver_symptom(exc: Exception) -> str:
    """Symptom code for a driver exception."""
    if isinstance(exc, IKError):
        return "no_ik"
    if isinstance(exc, ArmTimeoutError):
        return "arm_timeout"
    if isinstance(exc, OperatorStopError):
        return "operator_stop"
    return "driver_error"


def joint_goal(cell: Cell, tcp: np.ndarray, q_now: np.ndarray,
               any_closing_direction: bool = True) -> tuple[np.ndarray | None, str]:
    """The IK solution for a TCP pose (either closing direction) nearest in time to `q_now`, avoiding paths
    the singularity guard rejects when the guard is on; (None, symptom code) when there is none."""
    kin = cell.kin()
    vmax = np.asarray(kin.limits.velocity)
    best: tuple[float, np.ndarray] | None = None
    rejected = False
    for flip in (False, True) if any_closing_direction else (False,):
        target = tcp @ np.diag([-1.0, -1.0, 1.0, 1.0]) if flip else tcp
        for sol in kin.ik(target, reference_q=q_now):
            if cell.guard:
                path = q_now + np.linspace(0.0, 1.0, 12)[:, None] * (sol.q - q_now)
                if violations(path, kin.limits):
                    rejected = True
                    continue
            cost = float(np.max(np.abs(sol.q - q_now) / vmax))
            if best is None or cost < best[0]:
                best = (cost, sol.q)
    if best is None:
        return None, "singular" if rejected else "no_ik"
    return best[1], ""


def joint_trajectory(q0: np.ndarray, q1: np.ndarray, speed_fraction: float) -> JointTrajectory:
    """A smooth joint move within `speed_fraction` of the velocity and acceleration limits."""
    q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
    if float(np.max(np.abs(q1 - q0))) < 1e-6:
        return JointTrajectory(np.array([0.0, 0.05]), np.stack([q0, q1]))
    traj = time_parameterize(np.stack([q0, q1]), speed_scale=speed_fraction, dt=0.02)
    return JointTrajectory(traj.times, traj.positions)


def line_joints(kin, q_now: np.ndarray, end: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Joint waypoints of the straight TCP line to `end`: skills.motion's incremental solver, and where it
    stalls, the full IK on the same branch at 1 cm steps."""
    path = straight_line(kin, q_now, end, tol=2e-4)
    if path.ok:
        return path.joints, ""
    branch = solution_space(q_now)
    joints = [np.asarray(q_now, dtype=float)]
    for pose in interpolate_poses(kin.fk(q_now), end, linear_step=0.01)[1:]:
        sols = kin.ik(pose, reference_q=joints[-1], branches=(branch,), tol=2e-4)
        if not sols:
            return None, path.reason
        q = min((s.q for s in sols), key=lambda q: float(np.max(np.abs(q - joints[-1]))))
        if float(np.max(np.abs(q - joints[-1]))) > math.radians(12.0):
            return None, f"{path.reason}; the same-branch IK jumps"
        joints.append(q)
    return np.array(joints), ""


def line_trajectory(joints: np.ndarray, start: np.ndarray, end: np.ndarray, speed: float,
                    velocity_limits: np.ndarray) -> JointTrajectory:
    """Times for the joint waypoints of a straight TCP line: a cosine speed profile at mean `speed` m/s,
    stretched until every joint stays under 90 % of its velocity limit."""
    length = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
    n = len(joints)
    if n < 2:
        return JointTrajectory(np.array([0.0, 0.05]), np.stack([joints[0], joints[0]]))
    duration = max(length / speed, 0.1)
    tau = np.arccos(1.0 - 2.0 * np.linspace(0.0, 1.0, n)) / np.pi
    for _ in range(20):
        times = tau * duration
        vel = np.abs(np.diff(joints, axis=0) / np.maximum(np.diff(times), 1e-9)[:, None])
        ratio = float((vel / velocity_limits).max())
        if ratio <= 0.9:
            break
        duration *= ratio / 0.85
    return JointTrajectory(times, joints)


class StepRunner:
    """Runs steps in order; `poll(now)` returns 'running', 'done' or a StepFailure."""

    def __init__(self, cell: Cell, steps: list[Step], now: float) -> None:
        self.cell = cell
        self.steps = steps
        self.index = 0
        self.started = False
        self.step_start = now
        self.tcp_travel = 0.0
        self._from_tcp: np.ndarray | None = None
        self._misses = 0

    @property
    def current(self) -> Step | None:
        """The step in progress (None when all are done)."""
        return self.steps[self.index] if self.index < len(self.steps) else None

    def poll(self, now: float) -> str | StepFailure:
        """Start or check the current step; move on when it is done."""
        while True:
            step = self.current
            if step is None:
                return "done"
            if not self.started:
                failure = self._start(step, now)
                if failure is not None:
                    return failure
                self.started = True
                self.step_start = now
            outcome = self._check(step, now)
            if outcome != "done":
                return outcome
            self.index += 1
            self.started = False

    def halt(self) -> None:
        """Stop the arm where it is; the gripper keeps its grip."""
        self.cell.arm.stop()

    def _start(self, step: Step, now: float) -> StepFailure | None:
        arm, gripper, motion = self.cell.arm, self.cell.gripper, self.cell.motion
        try:
            if step.kind == "joint":
                q_now = arm.joint_positions()
                goal = step.joints
                if goal is None:
                    goal, code = joint_goal(self.cell, step.tcp, q_now, step.any_closing_direction)
                    if goal is None:
                        return StepFailure(code, f"{step.name}: no joint solution for the TCP at "
                                                 f"{np.round(1000 * step.tcp[:3, 3]).tolist()} mm")
                self._from_tcp = self.cell.kin().fk(q_now)
                arm.move_joint(joint_trajectory(q_now, goal, motion.joint_speed_fraction))
            elif step.kind == "line":
                q_now = arm.joint_positions()
                self._from_tcp = self.cell.kin().fk(q_now)
                joints, reason = line_joints(self.cell.kin(), q_now, step.tcp)
                if joints is None:
                    start = np.round(1000 * self._from_tcp[:3, 3]).tolist()
                    return StepFailure("no_ik", f"{step.name}: the straight line from {start} mm fails ({reason})")
                arm.move_joint(line_trajectory(joints, self._from_tcp, step.tcp, step.speed or motion.line_speed,
                                               np.asarray(self.cell.kin().limits.velocity)))
            elif step.kind == "open":
                gripper.open(step.width or None)
            elif step.kind == "grip":
                gripper.grip(step.width, step.force)
        except DriverError as exc:
            return StepFailure(driver_symptom(exc), f"{step.name}: {exc}")
        return None

    def _check(self, step: Step, now: float) -> str | StepFailure:
        arm, gripper = self.cell.arm, self.cell.gripper
        elapsed = now - self.step_start
        if step.kind in ("joint", "line"):
            status = arm.status()
            if status is MotionStatus.MOVING:
                # The grip sensor flickers while the fingers move with the arm: only a sustained loss counts.
                self._misses = self._misses + 1 if step.held and not gripper.object_detected() else 0
                if self._misses > LOST_GRIP_POLLS:
                    arm.stop()
                    return StepFailure("lost_in_transport", f"{step.name}: the piece left the gripper while moving")
                if elapsed > self.cell.motion.step_timeout:
                    arm.stop()
                    return StepFailure("arm_timeout", f"{step.name}: no result after {elapsed:.1f} s")
                return "running"
            if status is MotionStatus.STOPPED:
                # The runner stops the arm only on halt() or after reporting a failure, and polls no more then:
                # a STOPPED arm seen here was stopped from outside, by the operator (Recover waits it out).
                return StepFailure("operator_stop", f"{step.name}: the arm was stopped (operator stop)")
            if status is not MotionStatus.DONE:
                why = arm.last_error or status.value
                return StepFailure("driver_error", f"{step.name}: arm {status.value} ({why})")
            if self._from_tcp is not None:
                end = self.cell.kin().fk(arm.joint_positions())
                self.tcp_travel += float(np.linalg.norm(end[:3, 3] - self._from_tcp[:3, 3]))
                self._from_tcp = None
        elif step.kind in ("open", "grip"):
            if gripper.status() is MotionStatus.MOVING and elapsed < self.cell.motion.step_timeout:
                return "running"
        elif step.kind == "dwell":
            if elapsed < step.seconds - 1e-9:
                return "running"
        if step.held is True and not gripper.object_detected():
            code = "grasp_empty" if step.kind in ("grip", "dwell") else "lost_in_transport"
            return StepFailure(code, f"{step.name}: the gripper holds nothing (width "
                                     f"{1000 * gripper.width():.1f} mm)")
        return "done"


def above(pose: np.ndarray, height: float) -> np.ndarray:
    """The same pose raised by `height` (m)."""
    out = pose.copy()
    out[2, 3] += height
    return out


def at_height(pose: np.ndarray, z: float) -> np.ndarray:
    """The same pose at absolute height `z` (m)."""
    out = pose.copy()
    out[2, 3] = z
    return out


def yaw_of(pose: np.ndarray) -> float:
    """Angle of the pose's x axis in the table plane (rad)."""
    return math.atan2(pose[1, 0], pose[0, 0])
