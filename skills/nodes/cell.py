"""What skills use besides the world model: the driver interfaces, the piece observer, the command channel,
the kinematics and the settings of the cell, bundled as the `cell` blackboard entry the wiring provides.

Skills see hardware only through these interfaces (drivers.interfaces), never a backend's ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from drivers.interfaces import Arm, Camera, CameraFrame, Gripper
from skills.commands import CommandChannel
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout


@dataclass(frozen=True)
class PieceObservation:
    """One piece as an observer saw it: cube centres (n x 3, m), 6x6 pose covariance, cube size (m)."""

    letter: str
    cube_centres: np.ndarray
    covariance: np.ndarray
    cube_size: float


@dataclass(frozen=True)
class View:
    """One captured frame with the camera's optical frame in the base frame (4x4)."""

    frame: CameraFrame
    camera_to_base: np.ndarray
    intrinsics: Any = None  # CameraIntrinsics of the frame


class PieceObserver(Protocol):
    """Turns camera views into piece observations (the camera pipeline, or a test-only oracle)."""

    def observe(self, views: list[View], letters: tuple[str, ...]) -> list[PieceObservation]:
        """Observations of the pieces seen in `views`, restricted to `letters`."""
        ...


@dataclass(frozen=True)
class MotionSettings:
    """Speeds and heights the manipulation skills use (SI)."""

    joint_speed_fraction: float = 0.8  # of each joint's velocity limit, peak
    line_speed: float = 0.20  # m/s for vertical approach and retreat
    slow_line_speed: float = 0.08  # m/s for the last centimetres of insertion
    approach_height: float = 0.05  # m above grasp / release
    transport_height: float = 0.16  # m above the table while carrying
    finger_clearance: float = 0.012  # m each side when opening around a piece
    grip_force: float = 15.0  # N, the force law's target
    grip_squeeze: float = 0.015  # m the grip aims inside the piece's width
    grip_settle: float = 0.15  # s of force-law settling before lifting
    release_clearance: float = 0.002  # m above the seat when releasing
    step_timeout: float = 10.0  # s of clock time a motion step may take
    view_height: float = 0.50  # m camera height for an overview of the staging area


@dataclass
class Cell:
    """The run's hardware and services, as skills see them."""

    arm: Arm
    gripper: Gripper
    camera: Camera
    observer: PieceObserver
    commands: CommandChannel = field(default_factory=CommandChannel)
    layout: CellLayout = DEFAULT_LAYOUT
    motion: MotionSettings = field(default_factory=MotionSettings)
    kinematics: Any = None  # world_model.robot.kinematics.M0609Kinematics, created on first use
    scene: Any = None  # world_model.robot.collision_scene.CollisionScene, created on first use
    policy: Any = None  # learned_policy.policy.PlacementPolicy, loaded on first use
    policy_path: str | None = None
    guard: bool = True  # the singularity guard (an ablation turns it off)
    recovery: bool = True  # the Recover skill (an ablation turns it off)
    auto_start: bool = True  # simulation runs start without an operator command

    def kin(self) -> Any:
        """The shared placo kinematics (created on first use; placo import is slow)."""
        if self.kinematics is None:
            from world_model.robot.kinematics import M0609Kinematics

            self.kinematics = M0609Kinematics()
        return self.kinematics

    def collision_scene(self) -> Any:
        """The shared fcl collision scene of the cell (created on first use; planners set its contents)."""
        if self.scene is None:
            from world_model.robot.collision_scene import CollisionScene

            self.scene = CollisionScene(self.kin(), self.layout)
        return self.scene

    def placement_policy(self) -> Any:
        """The shipped DQN placement policy, or the one at `policy_path` (loaded on first use)."""
        if self.policy is None:
            from learned_policy.policy import PlacementPolicy

            self.policy = PlacementPolicy.load(self.policy_path)
        return self.policy
