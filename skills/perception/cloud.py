"""Depth images to point clouds: deprojection with pinhole intrinsics and the move into the base frame."""

from __future__ import annotations

from functools import cache

import numpy as np

from skills.perception.rigid import apply
from skills.perception.views import DepthView
from world_model.robot.tooling import CameraIntrinsics


@cache
def _rays(intrinsics: CameraIntrinsics) -> np.ndarray:
    u, v = np.meshgrid(np.arange(intrinsics.width), np.arange(intrinsics.height))
    rays = np.stack(
        [(u - intrinsics.cx) / intrinsics.fx, (v - intrinsics.cy) / intrinsics.fy, np.ones_like(u, dtype=float)],
        axis=-1,
    )
    rays.setflags(write=False)
    return rays


def deproject(depth: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """(H, W, 3) optical-frame points of a depth image (m); invalid pixels give (0, 0, 0)."""
    return _rays(intrinsics) * depth[..., None]


@cache
def _strided_rays(intrinsics: CameraIntrinsics, stride: int) -> np.ndarray:
    # A contiguous (N, 3) copy of every stride-th ray: gathering from the strided full-size array cost more
    # than the rest of view_points.
    rays = np.ascontiguousarray(_rays(intrinsics)[::stride, ::stride].reshape(-1, 3))
    rays.setflags(write=False)
    return rays


def view_points(view: DepthView, stride: int = 1) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Base-frame points of the valid pixels of a view (every `stride`-th pixel), their colours, and the
    optical-frame origin (camera centre) in the base frame."""
    depth = view.depth[::stride, ::stride]
    valid = depth > 0
    flat = valid.reshape(-1)
    points = _strided_rays(view.intrinsics, stride)[flat] * depth[valid][:, None]
    colors = None if view.rgb is None else view.rgb[::stride, ::stride][valid]
    return apply(view.camera_to_base, points), colors, view.camera_to_base[:3, 3].copy()
