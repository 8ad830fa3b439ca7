"""Rigid transforms as 4x4 numpy matrices: build, invert, apply, and measure differences (SI units)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def make_transform(rotation: np.ndarray, translation) -> np.ndarray:
    """The 4x4 homogeneous transform with a 3x3 rotation and a translation (m)."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = np.asarray(translation, dtype=float).reshape(3)
    return t


def invert(transform: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, without a general matrix inverse."""
    r = transform[:3, :3]
    return make_transform(r.T, -r.T @ transform[:3, 3])


def apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Transform an (N, 3) array of points."""
    return points @ transform[:3, :3].T + transform[:3, 3]


def rotation_z(angle: float) -> np.ndarray:
    """Rotation about z by `angle` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_angle(rotation: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix, in [0, pi]."""
    return float(np.arccos(np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)))


def rotvec(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad) of a rotation matrix."""
    return Rotation.from_matrix(rotation).as_rotvec()


def from_rotvec(vector) -> np.ndarray:
    """Rotation matrix of a rotation vector (axis * angle, rad)."""
    return Rotation.from_rotvec(np.asarray(vector, dtype=float)).as_matrix()


def orthonormalize(rotation: np.ndarray) -> np.ndarray:
    """The nearest proper rotation to a 3x3 matrix (SVD projection)."""
    u, _, vt = np.linalg.svd(rotation)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt
