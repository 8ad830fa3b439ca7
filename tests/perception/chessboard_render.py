"""Test-only renderer of a chessboard seen by a pinhole camera, with anti-aliasing by supersampling.

Pixel (u, v) has its centre at integer coordinates (OpenCV's convention), so corner ground truth is the plain
projection K [R | t] X.
"""

from __future__ import annotations

import numpy as np

from skills.perception.calibration import PATTERN, SQUARE_SIZE
from skills.perception.rigid import invert
from world_model.robot.tooling import CameraIntrinsics


def render_chessboard(
    board_to_camera: np.ndarray, intrinsics: CameraIntrinsics, pattern=PATTERN, square: float = SQUARE_SIZE,
    supersample: int = 3, noise: float = 2.0, rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Grey image (uint8) of a board with (cols+1) x (rows+1) squares and a one-square white margin; the board
    frame's origin is the first inner corner, x along the rows of corners."""
    h, w = intrinsics.height, intrinsics.width
    offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
    v, u = np.meshgrid(np.arange(h, dtype=float), np.arange(w, dtype=float), indexing="ij")
    camera_to_board = invert(board_to_camera)
    image = np.zeros((h, w))
    for du in offsets:
        for dv in offsets:
            rays = np.stack([(u + du - intrinsics.cx) / intrinsics.fx, (v + dv - intrinsics.cy) / intrinsics.fy,
                             np.ones_like(u)], axis=-1)
            d = rays @ camera_to_board[:3, :3].T
            o = camera_to_board[:3, 3]
            t = -o[2] / d[..., 2]
            x = o[0] + t * d[..., 0]
            y = o[1] + t * d[..., 1]
            i = np.floor(x / square).astype(int)
            j = np.floor(y / square).astype(int)
            on_board = (i >= -2) & (i <= pattern[0]) & (j >= -2) & (j <= pattern[1]) & (t > 0)
            squares = (i >= -1) & (i < pattern[0]) & (j >= -1) & (j < pattern[1])
            value = np.where(squares, np.where((i + j) % 2 == 0, 20.0, 235.0), 235.0)
            image += np.where(on_board, value, 90.0)
    image /= supersample**2
    if rng is not None and noise > 0:
        image += rng.normal(0, noise, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def project(points: np.ndarray, board_to_camera: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Pixel coordinates (pixel-centre convention) of board-frame points."""
    p = points @ board_to_camera[:3, :3].T + board_to_camera[:3, 3]
    return np.column_stack([intrinsics.fx * p[:, 0] / p[:, 2] + intrinsics.cx,
                            intrinsics.fy * p[:, 1] / p[:, 2] + intrinsics.cy])
