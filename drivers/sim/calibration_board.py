"""The hand-eye calibration chessboard of the simulated cell: 9 x 6 inner corners, 25 mm squares (10 x 7
squares) on a white board with one square of margin, lying flat on the table beside the robot base on the
-y side, clear of the staging, assembly and regrasp areas and of the transport paths between them.

It is built from boxes (black squares on a white backing) rather than a texture: an MJCF texture needs an
<asset> section outside the worldbody, and boxes put every corner exactly where `board_to_base` says.
Visual only (no collisions): the real board is a printed sheet taped to the table.
"""

from __future__ import annotations

import numpy as np

from world_model.cell_layout import CellLayout

PATTERN = (9, 6)  # inner corners per row, per column (the calibration code's convention)
SQUARE = 0.025
BOARD_CENTER = (0.05, -0.36)  # m, base frame: the centre of the inner-corner grid on the table
BACKING_THICKNESS = 0.001
SQUARE_THICKNESS = 0.0002
_VISUAL = 'contype="0" conaffinity="0"'


def board_to_base(table_z: float, center: tuple[float, float] = BOARD_CENTER) -> np.ndarray:
    """Board frame -> base frame: origin at inner corner 0 on the board's top face, x along a row of corners
    (base -y), y across the rows (base +x), z up towards the camera."""
    cols, rows = PATTERN
    rotation = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    transform = np.eye(4)
    transform[:3, :3] = rotation
    half = rotation[:, :2] @ np.array([(cols - 1) * SQUARE / 2, (rows - 1) * SQUARE / 2])
    transform[:3, 3] = [center[0] - half[0], center[1] - half[1], table_z + BACKING_THICKNESS + SQUARE_THICKNESS]
    return transform


def calibration_board_mjcf(layout: CellLayout, table_z: float, center: tuple[float, float] = BOARD_CENTER) -> str:
    """Worldbody MJCF of the board: a white backing and its black squares (the one diagonally outside corner 0
    is black, so the corner order is unambiguous)."""
    del layout  # the board's place is its own constant; the layout is taken for symmetry with the other areas
    cols, rows = PATTERN
    pose = board_to_base(table_z, center)
    rotation, origin = pose[:3, :3], pose[:3, 3]
    width, height = (cols + 3) * SQUARE, (rows + 3) * SQUARE  # the squares plus one square of margin each side
    backing_centre = origin + rotation[:, :2] @ np.array([(cols - 1) * SQUARE / 2, (rows - 1) * SQUARE / 2])
    backing_centre[2] = table_z + BACKING_THICKNESS / 2
    # The backing's x, y half sizes in base axes: board x runs along base y, board y along base x.
    parts = [
        f'<geom name="calibration_board" type="box" pos="{_f(backing_centre)}" '
        f'size="{height / 2} {width / 2} {BACKING_THICKNESS / 2}" rgba="0.95 0.95 0.95 1" {_VISUAL}/>'
    ]
    z = table_z + BACKING_THICKNESS + SQUARE_THICKNESS / 2
    for i in range(-1, cols):
        for j in range(-1, rows):
            if (i + j) % 2:
                continue
            centre = origin + rotation[:, :2] @ np.array([(i + 0.5) * SQUARE, (j + 0.5) * SQUARE])
            parts.append(
                f'<geom name="calibration_square_{i + 1}_{j + 1}" type="box" pos="{centre[0]:.6f} {centre[1]:.6f} {z:.6f}" '
                f'size="{SQUARE / 2} {SQUARE / 2} {SQUARE_THICKNESS / 2}" rgba="0.05 0.05 0.05 1" {_VISUAL}/>'
            )
    return "".join(parts)


def _f(values) -> str:
    return " ".join(f"{float(v):.6f}" for v in values)


__all__ = ["BOARD_CENTER", "PATTERN", "SQUARE", "board_to_base", "calibration_board_mjcf"]
