"""Test-only renderer of a chessboard seen by a pinhole camera: a high-resolution board texture, slightly
blurred against aliasing, warped into the image by the board's homography.

Pixel (u, v) has its centre at integer coordinates (OpenCV's convention, which warpPerspective follows), so
corner ground truth is the plain projection K [R | t] X.
"""

from __future__ import annotations

from functools import cache

import cv2
import numpy as np

from skills.perception.calibration import PATTERN, SQUARE_SIZE, camera_matrix
from world_model.robot.tooling import CameraIntrinsics

_TEXELS_PER_M = 4000.0


@cache
def _texture(pattern: tuple[int, int], square: float) -> tuple[np.ndarray, float]:
    # Squares (cols + 1) x (rows + 1) with the square diagonally outside corner 0 black, one square of margin.
    cols, rows = pattern
    margin = square
    width = (cols + 1) * square + 2 * margin
    height = (rows + 1) * square + 2 * margin
    x0 = -square - margin
    u = (np.arange(int(width * _TEXELS_PER_M)) + 0.5) / _TEXELS_PER_M + x0
    v = (np.arange(int(height * _TEXELS_PER_M)) + 0.5) / _TEXELS_PER_M + x0
    i = np.floor(u / square).astype(int)[None, :]
    j = np.floor(v / square).astype(int)[:, None]
    inside = (i >= -1) & (i < cols) & (j >= -1) & (j < rows)
    texture = np.where(inside & ((i + j) % 2 == 0), 20.0, 235.0).astype(np.float32)
    return cv2.GaussianBlur(texture, (0, 0), 1.5), x0


def render_chessboard(
    board_to_camera: np.ndarray, intrinsics: CameraIntrinsics, pattern=PATTERN, square: float = SQUARE_SIZE,
    noise: float = 2.0, rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Grey image (uint8) of the board on a mid-grey background; the board frame's origin is corner 0."""
    texture, x0 = _texture(tuple(pattern), square)
    # Texel (i, j) has its centre at board (x0 + (i + 0.5) / k, x0 + (j + 0.5) / k).
    texel_to_board = np.array([[1 / _TEXELS_PER_M, 0, x0 + 0.5 / _TEXELS_PER_M],
                               [0, 1 / _TEXELS_PER_M, x0 + 0.5 / _TEXELS_PER_M], [0, 0, 1]])
    board_to_image = camera_matrix(intrinsics) @ board_to_camera[:3, [0, 1, 3]]
    homography = board_to_image @ texel_to_board
    image = cv2.warpPerspective(texture, homography, (intrinsics.width, intrinsics.height), flags=cv2.INTER_LINEAR,
                                borderMode=cv2.BORDER_CONSTANT, borderValue=90.0)
    if rng is not None and noise > 0:
        image = image + rng.normal(0, noise, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def project(points: np.ndarray, board_to_camera: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Pixel coordinates (pixel-centre convention) of board-frame points."""
    p = points @ board_to_camera[:3, :3].T + board_to_camera[:3, 3]
    return np.column_stack([intrinsics.fx * p[:, 0] / p[:, 2] + intrinsics.cx,
                            intrinsics.fy * p[:, 1] / p[:, 2] + intrinsics.cy])
