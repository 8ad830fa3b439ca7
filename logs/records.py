"""Plain records the runner hands to the run logger (and the reader hands back): SI units, no ROS types.

They carry what the log needs and nothing else, so the world model, the policy and the planners can change
their own classes freely; the runner converts at the one place that wires everything together.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

Cell = tuple[int, int, int]
Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # x, y, z, w (the ROS order)

IDENTITY_QUAT: Quat = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True, slots=True)
class Pose:
    """A position (m) and an orientation quaternion (x, y, z, w)."""

    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Quat = IDENTITY_QUAT


@dataclass(frozen=True, slots=True)
class Transform:
    """The pose of frame `child` in frame `parent` (a /tf entry)."""

    parent: str
    child: str
    translation: Vec3 = (0.0, 0.0, 0.0)
    rotation: Quat = IDENTITY_QUAT


@dataclass(frozen=True, slots=True, eq=False)
class FrameSet:
    """Many frames of one /tf message: `children[i]` in `parents[i]`, row i of `values` = x, y, z (m), qx, qy,
    qz, qw. The per-tick robot frames come this way, as one array instead of one record per frame."""

    parents: tuple[str, ...]
    children: tuple[str, ...]
    values: Any  # N x 7, an array or nested sequences


@dataclass(frozen=True, slots=True)
class TreeNodeInfo:
    """One node of a tree: engine id, parent id (None for the root), name, path, type, kind and parameters."""

    id: int
    parent_id: int | None
    name: str
    path: str
    type: str
    params: Mapping[str, Any] = field(default_factory=dict)
    kind: str = ""  # action, condition, control or decorator


@dataclass(frozen=True, slots=True)
class PlacedPiece:
    """A piece in the assembly: letter, orientation index and the figure cells it fills."""

    piece: str
    orientation: int
    cells: tuple[Cell, ...]


@dataclass(frozen=True, slots=True)
class PieceTrack:
    """The filtered belief about one piece: state, pose, 6x6 covariance (row-major) and last detection time."""

    piece: str
    state: str
    pose: Pose = Pose()
    covariance: tuple[float, ...] = (0.0,) * 36
    last_seen: float = -1.0

    @property
    def position_sigma(self) -> float:
        """RMS of the position standard deviations (m), from the covariance diagonal."""
        c = self.covariance
        return math.sqrt(max(0.0, (c[0] + c[7] + c[14]) / 3.0)) if len(c) == 36 else 0.0


@dataclass(frozen=True, slots=True)
class WorldSnapshot:
    """What the world model holds at one moment: target figure, placed pieces, piece tracks, other entries."""

    target_figure: str = ""
    target_cells: tuple[Cell, ...] = ()
    placed: tuple[PlacedPiece, ...] = ()
    pieces: tuple[PieceTrack, ...] = ()
    entries: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class PlacementDecision:
    """A placement chosen for a piece, by whom, with its Q-value, the mask size and the best alternatives."""

    piece: str
    orientation: int
    cell: Cell
    source: str = "dqn"
    action: int = 0
    q_value: float = math.nan
    mask_size: int = 0
    candidates: tuple[tuple[int, float], ...] = ()  # (action, Q), best first


@dataclass(frozen=True, slots=True)
class GraspPlanRecord:
    """A grasp (kind 'grasp') or a regrasp (kind 'regrasp') plan: poses, width and the joint waypoints."""

    piece: str
    kind: str = "grasp"
    feasible: bool = True
    reason: str = ""
    pick_pose: Pose = Pose()
    place_pose: Pose = Pose()
    grasp_width: float = 0.0
    joint_names: tuple[str, ...] = ()
    waypoints: tuple[tuple[float, ...], ...] = ()  # rad, one row per waypoint
    waypoint_times: tuple[float, ...] = ()  # s from the plan's start
