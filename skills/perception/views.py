"""What perception consumes: one filtered RGB-D view with its camera pose, independent of the driver."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drivers.interfaces import CameraFrame
from skills.perception.depth_filter import clean_burst
from world_model.robot.tooling import CameraIntrinsics


@dataclass(frozen=True)
class DepthView:
    """Depth (m, 0 = no return) and colour aligned to it, with the optical frame's pose in the base frame.

    The optical frame follows the ROS/OpenCV convention: x right, y down, z along the viewing direction;
    pixel (u, v) has its centre at integer coordinates, so (cx, cy) are in that convention too.
    """

    depth: np.ndarray  # (H, W) float32
    rgb: np.ndarray | None  # (H, W, 3) uint8 or None
    intrinsics: CameraIntrinsics
    camera_to_base: np.ndarray  # (4, 4)


def view_from_burst(frames: Sequence[CameraFrame], intrinsics: CameraIntrinsics, camera_to_base: np.ndarray) -> DepthView:
    """Filter a burst of driver frames (temporal + spatial) into one view taken from `camera_to_base`."""
    depth, rgb = clean_burst([f.depth for f in frames], [f.rgb for f in frames])
    return DepthView(depth, rgb, intrinsics, np.asarray(camera_to_base, dtype=float))
