"""Tooling on the M0609 flange: the OnRobot RG2 gripper and the wrist RealSense D435i, as data.

Dimensions follow the RG2 and D435i datasheets, rounded; the TCP is the centre between the finger pads.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class RG2Gripper:
    """RG2 geometry and force range (SI). Fingers close along the flange x axis, symmetric about the TCP."""

    flange_to_tcp: float = 0.195
    stroke_min: float = 0.0
    stroke_max: float = 0.110
    force_min: float = 3.0
    force_max: float = 40.0
    # Housing above the fingers: 149 mm along the closing axis (x), 36 mm deep (y), 140 mm tall (z), as in the URDF.
    body_size: tuple[float, float, float] = (0.149, 0.036, 0.140)
    finger_size: tuple[float, float, float] = (0.010, 0.020, 0.045)  # thickness (x), width (y), length (z)
    pad_length: float = 0.020  # z extent of the pad at the fingertip that touches the piece


@dataclass(frozen=True, slots=True)
class GraspForceLaw:
    """The paper's grasp force law F = F_base + Kp (F_target - F_measured), capped at F_max (newtons)."""

    f_base: float = 5.0
    f_target: float = 15.0
    kp: float = 0.5
    f_max: float = 20.0

    def command(self, f_measured: float) -> float:
        """Force to command given the measured one, clipped to [0, f_max]."""
        return min(self.f_max, max(0.0, self.f_base + self.kp * (self.f_target - f_measured)))


@dataclass(frozen=True, slots=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels for a width x height image."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float


@dataclass(frozen=True, slots=True)
class D435iCamera:
    """RealSense D435i colour stream at 640x480 with depth aligned to it; mounted on the flange."""

    intrinsics: CameraIntrinsics = CameraIntrinsics(640, 480, 615.0, 615.0, 320.0, 240.0)
    depth_min: float = 0.1
    depth_max: float = 3.0
    depth_noise_sigma: float = 0.002  # the paper's 2 mm
    # Camera optical frame in the flange frame: offset (m) and rotation about flange z (rad); optical z
    # looks along the flange z axis, past the gripper body.
    mount_offset: tuple[float, float, float] = (0.0, -0.075, 0.030)
    mount_yaw: float = 0.0


RG2 = RG2Gripper()
FORCE_LAW = GraspForceLaw()
D435I = D435iCamera()
