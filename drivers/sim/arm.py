"""The simulated M0609: position servos follow joint trajectories within the hardware limits."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from drivers.interfaces import Arm, CartesianSolver, DriverError, IKError, JointTrajectory, MotionStatus
from drivers.sim.m0609_model import JOINT_LIMITS, JOINT_NAMES, VELOCITY_FEEDFORWARD, VELOCITY_LIMITS
from drivers.sim.scene import TCP_SITE
from drivers.sim.world import Command, SimWorld, index_or_slice

START_TOLERANCE = 0.05  # rad: a trajectory must start where the arm is
SETTLE_POSITION = 3e-4  # rad (0.15 mm at the TCP at half reach)
SETTLE_VELOCITY = 5e-3  # rad/s
SETTLE_TIMEOUT = 2.0  # s after the trajectory's end
LINE_STEP = 0.005  # m between Cartesian waypoints
LINE_ANGLE_STEP = np.deg2rad(2.0)
LINE_ANGULAR_SPEED = 1.0  # rad/s of TCP rotation during a line move


def _check_trajectory(traj: JointTrajectory, q_now: np.ndarray) -> None:
    if traj.positions.shape[1] != len(JOINT_NAMES):
        raise DriverError(f"move_joint: expected {len(JOINT_NAMES)} joints per point, got {traj.positions.shape[1]}")
    over = np.abs(traj.positions) > JOINT_LIMITS + 1e-9
    if over.any():
        point, joint = np.argwhere(over)[0]
        raise DriverError(f"move_joint: point {point} puts {JOINT_NAMES[joint]} at "
                          f"{traj.positions[point, joint]:.4f} rad, outside +-{JOINT_LIMITS[joint]:.4f}")
    if np.max(np.abs(traj.sample(0.0) - q_now)) > START_TOLERANCE:
        raise DriverError("move_joint: the trajectory does not start at the current joint positions")
    if len(traj.times) > 1:
        vel = np.abs(np.diff(traj.positions, axis=0) / np.diff(traj.times)[:, None])
        ratio = vel / VELOCITY_LIMITS
        if ratio.max() > 1.0 + 1e-6:
            seg, joint = np.unravel_index(np.argmax(ratio), ratio.shape)
            raise DriverError(f"move_joint: segment {seg} moves {JOINT_NAMES[joint]} at {vel[seg, joint]:.3f} rad/s, "
                              f"above its limit {VELOCITY_LIMITS[joint]:.3f}")


@dataclass(frozen=True, slots=True)
class ServoTrack:
    """A joint trajectory prepared for the position servos: segment durations and velocity feed-forward."""

    times: np.ndarray
    positions: np.ndarray
    segment_time: np.ndarray  # (N - 1,) s
    feedforward: np.ndarray  # (N - 1, 6): VELOCITY_FEEDFORWARD times each segment's velocity

    @classmethod
    def of(cls, traj: JointTrajectory) -> ServoTrack:
        """Precompute what every control step of `traj` needs."""
        segment_time = np.diff(traj.times)
        velocity = np.diff(traj.positions, axis=0) / segment_time[:, None]
        return cls(traj.times, traj.positions, segment_time, VELOCITY_FEEDFORWARD * velocity)

    def targets(self, elapsed: np.ndarray) -> np.ndarray:
        """Servo commands (position + velocity feed-forward) at the times `elapsed` (each < the duration), one
        row each; bit for bit `sample(e) + VELOCITY_FEEDFORWARD * sample_velocity(e)` of the trajectory."""
        times, positions = self.times, self.positions
        if len(times) == 1:
            return np.repeat(positions[:1] + 0.0, len(elapsed), axis=0)
        j = np.searchsorted(times, elapsed, side="right") - 1
        started = elapsed[0] > times[0]
        if not started:
            j = np.maximum(j, 0)
        w = ((elapsed - times[j]) / self.segment_time[j])[:, None]
        rows = (1.0 - w) * positions[j] + w * positions[j + 1] + self.feedforward[j]
        if not started:
            rows[elapsed <= times[0]] = positions[0] + 0.0  # before the start: the first point, no velocity
        return rows


def time_line_path(qs: np.ndarray, length: float, speed: float, rot_angle: float) -> np.ndarray:
    """Time stamps for waypoints spaced evenly along a path, with a cosine speed profile at mean `speed`,
    slowed where needed so no joint exceeds its velocity limit."""
    n = len(qs)
    duration = max(length / speed, rot_angle / LINE_ANGULAR_SPEED, 0.05)
    for _ in range(20):
        tau = np.arccos(1.0 - 2.0 * np.linspace(0.0, 1.0, n)) / np.pi  # inverse of s = (1 - cos(pi tau)) / 2
        times = tau * duration
        vel = np.abs(np.diff(qs, axis=0) / np.maximum(np.diff(times), 1e-9)[:, None])
        ratio = float((vel / VELOCITY_LIMITS).max()) if n > 1 else 0.0
        if ratio <= 0.95:
            return times
        duration *= ratio / 0.9
    raise DriverError("move_line: could not time the path within the joint velocity limits")


class SimArm(Arm):
    """Joint-position-controlled M0609 in MuJoCo; `move_line` solves IK with the given Cartesian solver, by
    default the world model's placo kinematics (created on first use)."""

    def __init__(self, world: SimWorld, solver: CartesianSolver | None = None) -> None:
        self._world = world
        self._solver = solver
        self._act = index_or_slice(np.array([world.model.actuator(f"act_{n}").id for n in JOINT_NAMES]))
        self._trajectory: JointTrajectory | None = None
        self._track: ServoTrack | None = None
        self._t0 = 0.0
        self._hold = world.arm_q()
        self._status = MotionStatus.IDLE
        self._error = ""
        world.add_controller(self._control)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The URDF joint names."""
        return JOINT_NAMES

    def joint_positions(self) -> np.ndarray:
        """Measured joint positions (rad)."""
        return self._world.arm_q()

    def joint_velocities(self) -> np.ndarray:
        """Measured joint velocities (rad/s)."""
        return self._world.arm_qd()

    def tcp_pose(self) -> np.ndarray:
        """Measured TCP pose (4x4, base frame) from the simulated joint state."""
        return self._world.site_pose(TCP_SITE)

    def set_solver(self, solver: CartesianSolver | None) -> None:
        """Install the IK used by `move_line` (the runner passes the world model's kinematics)."""
        self._solver = solver

    def move_joint(self, trajectory: JointTrajectory) -> None:
        """Validate (limits, velocities, start point) and start following `trajectory`."""
        _check_trajectory(trajectory, self.joint_positions())
        self._trajectory = trajectory
        self._track = ServoTrack.of(trajectory)
        self._t0 = self._world.time
        self._status = MotionStatus.MOVING
        self._error = ""

    def move_line(self, poses: Sequence[np.ndarray], speed: float) -> None:
        """Interpolate the TCP in straight lines through `poses`, solve IK at every waypoint, then follow it."""
        if self._solver is None:
            from drivers.sim.line_solver import KinematicsLineSolver

            self._solver = KinematicsLineSolver()
        if speed <= 0:
            raise DriverError(f"move_line: speed must be > 0 m/s, got {speed}")
        start = self.tcp_pose()
        corners = [start] + [np.asarray(p, dtype=float) for p in poses]
        q = self.joint_positions()
        qs = [q]
        length = 0.0
        angle = 0.0
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            dist = float(np.linalg.norm(b[:3, 3] - a[:3, 3]))
            rots = Rotation.from_matrix(np.stack([a[:3, :3], b[:3, :3]]))
            turn = float((rots[0].inv() * rots[1]).magnitude())
            n = max(1, int(np.ceil(max(dist / LINE_STEP, turn / LINE_ANGLE_STEP))))
            slerp = Slerp([0.0, 1.0], rots)
            for s in np.linspace(0.0, 1.0, n + 1)[1:]:
                target = np.eye(4)
                target[:3, :3] = slerp([s]).as_matrix()[0]
                target[:3, 3] = a[:3, 3] + s * (b[:3, 3] - a[:3, 3])
                q = self._solver(target, q)
                if q is None:
                    raise IKError(f"move_line: no IK solution at {np.round(target[:3, 3], 4).tolist()} m")
                qs.append(np.asarray(q, dtype=float))
            length += dist
            angle += turn
        qs_arr = np.array(qs)
        times = time_line_path(qs_arr, length, speed, angle)
        self.move_joint(JointTrajectory(times, qs_arr))

    def stop(self) -> None:
        """Drop the trajectory and hold the current position (the servos brake the arm)."""
        self._hold = self.joint_positions()
        if self._status == MotionStatus.MOVING:
            self._status = MotionStatus.STOPPED
        self._trajectory = None
        self._track = None

    def status(self) -> MotionStatus:
        """IDLE, MOVING, DONE (settled at the goal), STOPPED or FAILED."""
        return self._status

    @property
    def last_error(self) -> str:
        """Why the last motion failed."""
        return self._error

    def _control(self, times: np.ndarray) -> Command:
        traj = self._trajectory
        if traj is None:
            self._world.data.ctrl[self._act] = self._hold
            return Command(len(times))
        elapsed = times - self._t0
        moving = int(np.searchsorted(elapsed, traj.duration, side="left"))  # steps that start before the end
        if moving:
            return Command(moving, self._act, self._track.targets(elapsed[:moving]))
        # Past the end the command is the goal; whether the arm settled is checked before every step.
        e = float(elapsed[0])
        self._world.data.ctrl[self._act] = traj.sample(e) + VELOCITY_FEEDFORWARD * traj.sample_velocity(e)
        goal = traj.positions[-1]
        q, qd = self._world.arm_q(), self._world.arm_qd()
        if np.max(np.abs(q - goal)) < SETTLE_POSITION and np.max(np.abs(qd)) < SETTLE_VELOCITY:
            self._finish(MotionStatus.DONE, goal, "")
        elif e > traj.duration + SETTLE_TIMEOUT:
            self._finish(MotionStatus.FAILED, q, f"did not settle within {SETTLE_TIMEOUT} s of the trajectory end")
        return Command(1)

    def _finish(self, status: MotionStatus, hold: np.ndarray, error: str) -> None:
        self._status = status
        self._hold = hold
        self._error = error
        self._trajectory = None
        self._track = None
