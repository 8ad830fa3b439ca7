"""Doosan posx [x, y, z mm, A, B, C deg, ZYZ intrinsic R = Rz(A) Ry(B) Rz(C)] to and from SI poses (4x4).

At B = 0 (only A + C defined) and B = 180 deg (only A - C defined) the choice is canonical and continuous:
A keeps the previous waypoint's value (0 without one) and C takes the rest, unwrapped next to the previous C,
so successive waypoints never jump by 180/360 deg. Away from the singularity, of the two ZYZ triples of a
rotation, (B, A, C) and (-B, A + 180, C + 180), the one nearer the previous waypoint is chosen.
"""

from __future__ import annotations

import numpy as np

# |sin B| below this counts as exactly singular: A and C are then no longer separately measurable in float64.
SINGULAR_SIN_B = 1e-9


def rot_z(angle: float) -> np.ndarray:
    """Rotation matrix about z by `angle` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation matrix about y by `angle` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_x(angle: float) -> np.ndarray:
    """Rotation matrix about x by `angle` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def matrix_from_zyz(a: float, b: float, c: float) -> np.ndarray:
    """R = Rz(a) Ry(b) Rz(c), angles in rad."""
    return rot_z(a) @ rot_y(b) @ rot_z(c)


def _unwrap_near(angle: float, reference: float) -> float:
    return angle + 2.0 * np.pi * np.round((reference - angle) / (2.0 * np.pi))


def zyz_from_matrix(rotation: np.ndarray, previous: tuple[float, float, float] | None = None) -> np.ndarray:
    """ZYZ angles (a, b, c) in rad of a rotation matrix; continuous with `previous` (a, b, c) when given."""
    r = np.asarray(rotation, dtype=float)
    sin_b = float(np.hypot(r[0, 2], r[1, 2]))
    b = float(np.arctan2(sin_b, r[2, 2]))
    if sin_b < SINGULAR_SIN_B:
        a_prev = 0.0 if previous is None else float(previous[0])
        c_prev = 0.0 if previous is None else float(previous[2])
        if r[2, 2] > 0:  # b = 0: R = Rz(a + c)
            total = float(np.arctan2(r[1, 0], r[0, 0]))
            b = 0.0
            c = _unwrap_near(total - a_prev, c_prev)
        else:  # b = pi: R = Rz(a - c) Ry(pi)
            diff = float(np.arctan2(-r[0, 1], -r[0, 0]))
            b = np.pi
            c = _unwrap_near(a_prev - diff, c_prev)
        if previous is not None and b != 0.0 and previous[1] < 0:
            b = -np.pi  # stay on the branch the previous waypoint used
        return np.array([a_prev, b, c])
    a = float(np.arctan2(r[1, 2], r[0, 2]))
    c = float(np.arctan2(r[2, 1], -r[2, 0]))
    if previous is None:
        return np.array([a, b, c])
    candidates = [np.array([a, b, c]), np.array([a + np.pi, -b, c + np.pi])]
    best = None
    for cand in candidates:
        cand = np.array([_unwrap_near(cand[0], previous[0]), cand[1], _unwrap_near(cand[2], previous[2])])
        cost = float(np.sum(np.abs(cand - np.asarray(previous, dtype=float))))
        if best is None or cost < best[0]:
            best = (cost, cand)
    return best[1]


def pose_from_posx(posx) -> np.ndarray:
    """4x4 SI pose (m) from a Doosan posx [x, y, z mm, A, B, C deg]."""
    p = np.asarray(posx, dtype=float)
    if p.shape != (6,):
        raise ValueError(f"posx needs 6 numbers [x, y, z, A, B, C], got shape {p.shape}")
    pose = np.eye(4)
    pose[:3, :3] = matrix_from_zyz(*np.deg2rad(p[3:]))
    pose[:3, 3] = p[:3] / 1000.0
    return pose


def posx_from_pose(pose: np.ndarray, previous_posx=None) -> np.ndarray:
    """Doosan posx [x, y, z mm, A, B, C deg] of a 4x4 SI pose; A/C continuous with `previous_posx` if given."""
    pose = np.asarray(pose, dtype=float)
    prev = None if previous_posx is None else tuple(np.deg2rad(np.asarray(previous_posx, dtype=float)[3:]))
    angles = np.rad2deg(zyz_from_matrix(pose[:3, :3], prev))
    return np.concatenate([pose[:3, 3] * 1000.0, angles])


def posx_path(poses, start_posx=None) -> list[np.ndarray]:
    """posx of successive poses, each continuous with the one before (for move_line / spline waypoints)."""
    out: list[np.ndarray] = []
    previous = start_posx
    for pose in poses:
        previous = posx_from_pose(pose, previous)
        out.append(previous)
    return out
