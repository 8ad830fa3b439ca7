"""Random stable initial layouts: each piece rests on one of its stable faces, at a random yaw, apart.

A resting pose is one of the 24 cube rotations with the piece's lowest cells on the table; it is stable when
the centre of mass projects inside the convex hull of the bottom cells' footprint, with a margin.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from world_model.cell_layout import Area
from world_model.puzzle.pieces import PIECES, piece_by_name
from world_model.puzzle.rotations import ROTATIONS

STABILITY_MARGIN = 0.15  # in cube units: how far inside the support polygon the centre of mass must be
MIN_CUBE_GAP = 0.030  # smallest gap between cubes of different pieces (m): room for a finger on each side


@dataclass(frozen=True, slots=True)
class PiecePose:
    """A piece frame pose: origin at the centre of its reference cell (0, 0, 0), axes along the cell grid."""

    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # w, x, y, z

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform of the piece frame in the base frame."""
        w, x, y, z = self.quat
        t = np.eye(4)
        t[:3, :3] = Rotation.from_quat([x, y, z, w]).as_matrix()
        t[:3, 3] = self.position
        return t


def _support_is_stable(cells: np.ndarray) -> bool:
    bottom = cells[cells[:, 2] == cells[:, 2].min()]
    corners = np.array([(x + dx, y + dy) for x, y, _ in bottom for dx in (-0.5, 0.5) for dy in (-0.5, 0.5)])
    com = cells[:, :2].mean(axis=0)
    hull = ConvexHull(corners)
    # Hull facets: normal . p + offset <= 0 inside; require the margin on every facet.
    return bool(np.all(hull.equations[:, :2] @ com + hull.equations[:, 2] <= -STABILITY_MARGIN))


@cache
def stable_rotations(letter: str) -> tuple[int, ...]:
    """Indices into ROTATIONS of the resting orientations of a piece that are statically stable."""
    cells = np.array(piece_by_name(letter).cells)
    return tuple(i for i, rot in enumerate(ROTATIONS) if _support_is_stable(cells @ rot.T))


def resting_pose(letter: str, rotation_index: int, yaw: float, centre_xy: tuple[float, float],
                 cube_size: float, table_z: float, clearance: float = 0.0005) -> PiecePose:
    """Pose that rests the piece in orientation `rotation_index`, turned by `yaw`, centred over `centre_xy`."""
    cells = np.array(piece_by_name(letter).cells, dtype=float)
    rot = Rotation.from_euler("z", yaw) * Rotation.from_matrix(ROTATIONS[rotation_index].astype(float))
    rotated = rot.apply(cells * cube_size)
    centroid_xy = rotated[:, :2].mean(axis=0)
    z = table_z + cube_size / 2 - rotated[:, 2].min() + clearance
    x, y, zq, w = rot.as_quat()
    pos = (centre_xy[0] - centroid_xy[0], centre_xy[1] - centroid_xy[1], z)
    return PiecePose(tuple(float(v) for v in pos), (float(w), float(x), float(y), float(zq)))


def cube_centres(letter: str, pose: PiecePose, cube_size: float) -> np.ndarray:
    """World positions of a piece's cube centres for a pose."""
    cells = np.array(piece_by_name(letter).cells, dtype=float) * cube_size
    m = pose.matrix()
    return cells @ m[:3, :3].T + m[:3, 3]


def random_layout(rng: np.random.Generator, area: Area, cube_sizes: dict[str, float], table_z: float,
                  grid: tuple[int, int] = (4, 2), max_tries: int = 200) -> dict[str, PiecePose]:
    """Stable, non-overlapping resting poses for all seven pieces inside `area`.

    The area is cut into a grid of slots; each piece gets its own random slot, then a random stable
    orientation, yaw and position in it (rejection sampling keeps it in the area and apart from the others).
    """
    nx, ny = grid
    slot_w, slot_h = area.size[0] / nx, area.size[1] / ny
    x0, y0 = area.center[0] - area.size[0] / 2, area.center[1] - area.size[1] / 2
    for _ in range(50):
        slots = rng.permutation(nx * ny)[: len(PIECES)]
        poses: dict[str, PiecePose] = {}
        placed: list[np.ndarray] = []
        for piece, slot in zip(PIECES, slots, strict=False):
            letter = piece.letter
            s = cube_sizes[letter]
            sx, sy = x0 + (slot % nx + 0.5) * slot_w, y0 + (slot // nx + 0.5) * slot_h
            for _ in range(max_tries):
                rot_index = int(rng.choice(stable_rotations(letter)))
                yaw = float(rng.uniform(-np.pi, np.pi))
                centre = (sx + float(rng.uniform(-0.2, 0.2)) * slot_w, sy + float(rng.uniform(-0.2, 0.2)) * slot_h)
                pose = resting_pose(letter, rot_index, yaw, centre, s, table_z)
                cubes = cube_centres(letter, pose, s)
                if not all(area.contains(x, y, margin=s * 0.71) for x, y, _ in cubes):
                    continue
                # Cube centres further apart than one cube diagonal plus the gap cannot overlap or crowd.
                if any(np.min(np.linalg.norm(cubes[:, None, :2] - other[None, :, :2], axis=2))
                       < s * np.sqrt(2) + MIN_CUBE_GAP for other in placed):
                    continue
                poses[letter] = pose
                placed.append(cubes)
                break
            else:
                break
        if len(poses) == len(PIECES):
            return poses
    raise RuntimeError(f"random_layout: could not place all pieces apart in an area of {area.size} m")
