"""The hardware interfaces skills see: `Arm`, `Gripper`, `Camera`, and `Clock` (re-exported from drivers.clock).

All commands are non-blocking: a motion starts and `status()` reports its progress, so a behaviour-tree
tick never waits. SI units throughout (rad, m, s, N); poses are 4x4 homogeneous transforms in the robot
base frame. Backends raise `DriverError` (or a subclass) for commands they refuse or cannot execute.
"""

from __future__ import annotations

import abc
import enum
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from drivers.clock import Clock
from world_model.robot.tooling import CameraIntrinsics

__all__ = [
    "Arm", "ArmTimeoutError", "Camera", "CameraFrame", "CartesianSolver", "Clock", "DriverError", "Gripper",
    "IKError", "JointTrajectory", "MotionStatus", "OperatorStopError",
]


class MotionStatus(enum.Enum):
    """State of the last motion command of an arm or gripper."""

    IDLE = "idle"  # nothing commanded yet
    MOVING = "moving"
    DONE = "done"  # reached the goal and settled
    STOPPED = "stopped"  # halted by stop() before the goal
    FAILED = "failed"  # the driver gave up (see `last_error`)


class DriverError(RuntimeError):
    """A driver refused or failed a command."""


class IKError(DriverError):
    """No joint solution for a Cartesian target."""


class ArmTimeoutError(DriverError):
    """The arm did not answer in time."""


class OperatorStopError(DriverError):
    """Motion is blocked because the operator stopped the cell."""


@dataclass(frozen=True, slots=True)
class JointTrajectory:
    """Joint positions (N x 6, rad) at times (N, s) from the start of the motion; times strictly increase."""

    times: np.ndarray
    positions: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        positions = np.asarray(self.positions, dtype=float)
        if times.ndim != 1 or positions.ndim != 2 or positions.shape[0] != times.shape[0] or len(times) == 0:
            raise ValueError(f"JointTrajectory: times (N,) and positions (N, dof) expected, got "
                             f"{times.shape} and {positions.shape}")
        if np.any(np.diff(times) <= 0) or times[0] < 0:
            raise ValueError("JointTrajectory: times must start >= 0 and strictly increase")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "positions", positions)

    @property
    def duration(self) -> float:
        """Time of the last point (s)."""
        return float(self.times[-1])

    def sample(self, t: float) -> np.ndarray:
        """Joint positions at time `t` by linear interpolation, clamped to the ends."""
        times = self.times
        if t <= times[0]:
            return self.positions[0].copy()
        if t >= times[-1]:
            return self.positions[-1].copy()
        i = int(np.searchsorted(times, t, side="right"))
        w = (t - times[i - 1]) / (times[i] - times[i - 1])
        return (1.0 - w) * self.positions[i - 1] + w * self.positions[i]

    def sample_velocity(self, t: float) -> np.ndarray:
        """Joint velocities of the piecewise-linear path at time `t` (zero outside it)."""
        times = self.times
        if t <= times[0] or t >= times[-1]:
            return np.zeros(self.positions.shape[1])
        i = int(np.searchsorted(times, t, side="right"))
        return (self.positions[i] - self.positions[i - 1]) / (times[i] - times[i - 1])


# Maps a TCP pose (4x4, base frame) and a seed joint vector to joint positions, or None if unreachable.
CartesianSolver = Callable[[np.ndarray, np.ndarray], "np.ndarray | None"]


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """One RGB-D capture: colour (H x W x 3 uint8), depth aligned to it (H x W float32 m, 0 = no data), stamp (s)."""

    rgb: np.ndarray
    depth: np.ndarray
    stamp: float


class Arm(abc.ABC):
    """A six-axis arm with joint-position motion, Cartesian line motion and a stop."""

    @property
    @abc.abstractmethod
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in command order."""

    @abc.abstractmethod
    def joint_positions(self) -> np.ndarray:
        """Measured joint positions (rad)."""

    @abc.abstractmethod
    def joint_velocities(self) -> np.ndarray:
        """Measured joint velocities (rad/s)."""

    @abc.abstractmethod
    def move_joint(self, trajectory: JointTrajectory) -> None:
        """Start following a joint trajectory (its first point should be the current position)."""

    @abc.abstractmethod
    def move_line(self, poses: Sequence[np.ndarray], speed: float) -> None:
        """Start a Cartesian motion of the TCP through `poses` (4x4, base frame) in straight lines at `speed` m/s."""

    @abc.abstractmethod
    def stop(self) -> None:
        """Halt the current motion and hold position."""

    @abc.abstractmethod
    def status(self) -> MotionStatus:
        """State of the last motion command."""

    @property
    @abc.abstractmethod
    def last_error(self) -> str:
        """Why the last motion failed ("" if it did not)."""


class Gripper(abc.ABC):
    """A parallel gripper: open, grip with a width and a force, and what it senses."""

    @abc.abstractmethod
    def open(self, width: float | None = None) -> None:
        """Open to `width` m (fully when None)."""

    @abc.abstractmethod
    def grip(self, width: float, force: float) -> None:
        """Close towards `width` m, squeezing with at most `force` N once an object stops the fingers."""

    @abc.abstractmethod
    def width(self) -> float:
        """Current opening between the finger pads (m)."""

    @abc.abstractmethod
    def force(self) -> float:
        """Current grip force (N)."""

    @abc.abstractmethod
    def object_detected(self) -> bool:
        """Whether a grip stopped on an object before reaching its target width."""

    @abc.abstractmethod
    def status(self) -> MotionStatus:
        """State of the last open/grip command."""


class Camera(abc.ABC):
    """A calibrated RGB-D camera on the flange."""

    @property
    @abc.abstractmethod
    def intrinsics(self) -> CameraIntrinsics:
        """Pinhole intrinsics of the colour image (depth is aligned to it)."""

    @abc.abstractmethod
    def mounting(self) -> np.ndarray:
        """Calibrated camera optical frame in the flange frame (4x4; optical z forward, y down)."""

    @abc.abstractmethod
    def capture(self) -> CameraFrame:
        """Take one RGB-D frame now."""
