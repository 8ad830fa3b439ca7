"""Driver wrappers that apply the injector's active faults to any Arm, Gripper or Camera backend.

How each fault shows itself (what a skill sees):
- grasp_slip: the gripper backs off by `loosen` m at minimum force, so the piece slides out (in simulation it
  falls by contact physics; nothing is teleported); object_detected() then reports the truth.
- failed_grasp: the next grip is not executed (fingers stay open): the grip ends with no object.
- camera_blackout: frames are black with no depth (all zeros) for `duration` s.
- ik_error: the next `count` arm motion commands (move_joint or move_line) raise IKError, as a controller that
  finds no joint solution for the commanded motion would; the arm does not move.
- driver_error: the next `count` motion commands raise DriverError with the given message.
- arm_timeout: the arm halts and stops answering for `duration` s: commands are swallowed, status stays
  MOVING, the joint state freezes at its last value.
- operator_stop: the arm halts; motion commands raise OperatorStopError for `duration` s.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drivers.faults.injector import FaultInjector
from drivers.interfaces import (
    Arm,
    Camera,
    CameraFrame,
    DriverError,
    Gripper,
    IKError,
    JointTrajectory,
    MotionStatus,
    OperatorStopError,
)
from world_model.robot.tooling import RG2, CameraIntrinsics


class FaultyGripper(Gripper):
    """A Gripper with grasp slip and failed grasp injected."""

    def __init__(self, inner: Gripper, injector: FaultInjector) -> None:
        self.inner = inner
        self._injector = injector
        injector.set_action("grasp_slip", self._slip)

    def __getattr__(self, name: str):
        # Backend extras (e.g. the simulator's close) pass through unchanged.
        return getattr(self.inner, name)

    def _slip(self, spec) -> str:
        width = self.inner.width()
        self.inner.grip(min(width + float(spec.params["loosen"]), RG2.stroke_max), RG2.force_min)
        return f"gripper loosened from {width * 1e3:.1f} mm by {float(spec.params['loosen']) * 1e3:.1f} mm"

    def open(self, width: float | None = None) -> None:
        """Open (an open ends any slip in progress)."""
        self._injector.notify("open")
        self.inner.open(width)

    def grip(self, width: float, force: float) -> None:
        """Grip, unless a failed grasp swallows it."""
        self._injector.notify("grip")
        if self._injector.consume("failed_grasp") is not None:
            return
        self.inner.grip(width, force)

    def width(self) -> float:
        """Finger opening (m)."""
        self._injector.poll()
        return self.inner.width()

    def force(self) -> float:
        """Grip force (N)."""
        return self.inner.force()

    def object_detected(self) -> bool:
        """Whether an object is held."""
        self._injector.poll()
        return self.inner.object_detected()

    def status(self) -> MotionStatus:
        """Status of the last gripper command."""
        self._injector.poll()
        return self.inner.status()


class FaultyArm(Arm):
    """An Arm with IK/driver errors, timeouts and operator stops injected; emits the `transport` event."""

    def __init__(self, inner: Arm, injector: FaultInjector, gripper: Gripper | None = None) -> None:
        self.inner = inner
        self._injector = injector
        self._gripper = gripper
        self._frozen_q: np.ndarray | None = None
        self._holding_before = False
        injector.set_action("arm_timeout", self._halt_and_freeze)
        injector.set_action("operator_stop", self._halt)

    def _halt(self, spec) -> str:
        self.inner.stop()
        return "arm halted"

    def _halt_and_freeze(self, spec) -> str:
        self.inner.stop()
        self._frozen_q = self.inner.joint_positions()
        return "arm halted and stopped answering"

    def __getattr__(self, name: str):
        # Backend extras (e.g. the simulator's tcp_pose) pass through unchanged.
        return getattr(self.inner, name)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names."""
        return self.inner.joint_names

    def _timed_out(self) -> bool:
        if self._injector.active("arm_timeout") is not None:
            return True
        self._frozen_q = None
        return False

    def joint_positions(self) -> np.ndarray:
        """Joint positions (frozen while the arm does not answer)."""
        if self._timed_out() and self._frozen_q is not None:
            return self._frozen_q.copy()
        return self.inner.joint_positions()

    def joint_velocities(self) -> np.ndarray:
        """Joint velocities (zeros while frozen)."""
        if self._timed_out():
            return np.zeros(len(self.joint_names))
        return self.inner.joint_velocities()

    def _before_motion(self, event: str) -> bool:
        """Emit events and apply command faults; False when the command is swallowed."""
        inj = self._injector
        inj.notify(event)
        holding = self._gripper is not None and self._gripper.object_detected()
        if holding:
            inj.notify("transport")
        if inj.active("operator_stop") is not None:
            raise OperatorStopError(f"{event}: the operator stopped the cell")
        error = inj.consume("driver_error")
        if error is not None:
            raise DriverError(f"{event}: {error.spec.params['message']}")
        return not self._timed_out()

    def _refuse_on_ik_error(self, command: str) -> None:
        if self._injector.consume("ik_error") is not None:
            raise IKError(f"{command}: injected IK failure (no joint solution for the commanded motion)")

    def move_joint(self, trajectory: JointTrajectory) -> None:
        """Follow a joint trajectory (unless a fault refuses or swallows it)."""
        if not self._before_motion("move_joint"):
            return
        self._refuse_on_ik_error("move_joint")
        self.inner.move_joint(trajectory)

    def move_line(self, poses: Sequence[np.ndarray], speed: float) -> None:
        """Cartesian line motion (unless a fault refuses or swallows it)."""
        if not self._before_motion("move_line"):
            return
        self._refuse_on_ik_error("move_line")
        self.inner.move_line(poses, speed)

    def stop(self) -> None:
        """Halt."""
        self._injector.poll()
        self.inner.stop()

    def status(self) -> MotionStatus:
        """MOVING while the arm does not answer, STOPPED during an operator stop."""
        if self._timed_out():
            return MotionStatus.MOVING
        if self._injector.active("operator_stop") is not None:
            return MotionStatus.STOPPED
        return self.inner.status()

    @property
    def last_error(self) -> str:
        """Why the last motion failed."""
        return self.inner.last_error


class FaultyCamera(Camera):
    """A Camera with blackouts injected."""

    def __init__(self, inner: Camera, injector: FaultInjector) -> None:
        self.inner = inner
        self._injector = injector

    def __getattr__(self, name: str):
        # Backend extras (e.g. the simulator's close) pass through unchanged.
        return getattr(self.inner, name)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        """Intrinsics of the wrapped camera."""
        return self.inner.intrinsics

    def mounting(self) -> np.ndarray:
        """Extrinsics of the wrapped camera."""
        return self.inner.mounting()

    def capture(self) -> CameraFrame:
        """A frame, or a black one with no depth during a blackout."""
        self._injector.notify("capture")
        if self._injector.active("camera_blackout") is not None:
            intr = self.inner.intrinsics
            return CameraFrame(np.zeros((intr.height, intr.width, 3), np.uint8),
                               np.zeros((intr.height, intr.width), np.float32), self._injector.clock.now())
        return self.inner.capture()
