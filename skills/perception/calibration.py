"""Camera calibration with OpenCV: intrinsics from chessboard views (9x6 inner corners, 25 mm squares) and
the camera's mounting on the flange by hand-eye calibration (Tsai-Lenz by default) from robot poses; the
result is saved to and loaded from YAML (SI units, rotations as 3x3 matrices)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml
from scipy.optimize import least_squares

from skills.perception.rigid import (
    from_rotvec,
    invert,
    make_transform,
    orthonormalize,
    rotation_angle,
    rotvec,
)
from world_model.robot.tooling import CameraIntrinsics

PATTERN = (9, 6)  # inner corners per row, per column
SQUARE_SIZE = 0.025

HAND_EYE_METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}


@dataclass(frozen=True)
class IntrinsicsCalibration:
    """Pinhole intrinsics, OpenCV distortion coefficients and the reprojection RMS (pixels)."""

    intrinsics: CameraIntrinsics
    distortion: np.ndarray
    rms: float


@dataclass(frozen=True)
class HandEyeCalibration:
    """Camera optical frame in the flange frame, and how consistently it maps the board into the base frame:
    the spread (RMS about their mean) of the board's base-frame position (m) and orientation (rad)."""

    camera_to_flange: np.ndarray
    method: str
    board_position_spread: float
    board_rotation_spread: float
    num_poses: int

    def acceptable(self, max_position_spread: float = 0.002, max_rotation_spread: float = np.radians(0.5),
                   min_poses: int = 10) -> bool:
        """Whether the calibration is consistent enough to use (the calibration mission's check)."""
        return (
            self.num_poses >= min_poses
            and self.board_position_spread <= max_position_spread
            and self.board_rotation_spread <= max_rotation_spread
        )


@dataclass(frozen=True)
class CameraCalibration:
    """Everything a mission loads: intrinsics, distortion and the camera mounting."""

    intrinsics: CameraIntrinsics
    distortion: np.ndarray
    camera_to_flange: np.ndarray
    reprojection_rms: float = 0.0
    method: str = "tsai"


class CalibrationFileError(ValueError):
    """A calibration YAML file is missing, malformed or incomplete."""


def board_points(pattern: tuple[int, int] = PATTERN, square: float = SQUARE_SIZE) -> np.ndarray:
    """Inner-corner positions in the board frame (z = 0), row-major as OpenCV reports them (m). The board has
    (cols + 1) x (rows + 1) squares; the square diagonally outside corner 0 is black, and z points at the camera."""
    cols, rows = pattern
    grid = np.zeros((rows * cols, 3), dtype=np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return grid


def find_chessboard(image: np.ndarray, pattern: tuple[int, int] = PATTERN) -> np.ndarray | None:
    """Sub-pixel inner corners (N, 2) of a chessboard in a grey or RGB image, or None if not found."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    found, corners = cv2.findChessboardCorners(
        gray, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    )
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria).reshape(-1, 2)
    return _canonical_order(gray, corners, pattern)


def _canonical_order(gray: np.ndarray, corners: np.ndarray, pattern: tuple[int, int]) -> np.ndarray:
    # OpenCV may enumerate the corners from any end. Fix the order so that the board's z axis (x along a row
    # of corners, y across rows) points at the camera, and so that the square diagonally outside corner 0 is
    # black: our board (one even, one odd square count) is not symmetric under a half turn.
    grid = corners.reshape(pattern[1], pattern[0], 2)
    along, across = grid[0, 1] - grid[0, 0], grid[1, 0] - grid[0, 0]
    if along[0] * across[1] - along[1] * across[0] > 0:
        grid = grid[::-1]
    c0 = grid[0, 0]
    along, across = 0.5 * (grid[0, 1] - c0), 0.5 * (grid[1, 0] - c0)

    def sample(point: np.ndarray) -> float:
        x = int(np.clip(round(point[0]), 0, gray.shape[1] - 1))
        y = int(np.clip(round(point[1]), 0, gray.shape[0] - 1))
        return float(gray[y, x])

    # Diagonal squares share a colour, so compare the outer diagonal square with its neighbour along the row.
    if sample(c0 - along - across) > sample(c0 + along - across):
        grid = grid[::-1, ::-1]
    return grid.reshape(-1, 2).copy()


def camera_matrix(intrinsics: CameraIntrinsics) -> np.ndarray:
    """The 3x3 OpenCV camera matrix."""
    return np.array([[intrinsics.fx, 0, intrinsics.cx], [0, intrinsics.fy, intrinsics.cy], [0, 0, 1]], dtype=float)


def calibrate_intrinsics(
    corner_sets: Sequence[np.ndarray], image_size: tuple[int, int],
    pattern: tuple[int, int] = PATTERN, square: float = SQUARE_SIZE,
) -> IntrinsicsCalibration:
    """Intrinsics and distortion from the detected corners of several views; image_size is (width, height)."""
    if len(corner_sets) < 3:
        raise ValueError(f"intrinsics calibration needs at least 3 chessboard views, got {len(corner_sets)}")
    objects = [board_points(pattern, square)] * len(corner_sets)
    images = [c.reshape(-1, 1, 2).astype(np.float32) for c in corner_sets]
    rms, matrix, distortion, _, _ = cv2.calibrateCamera(objects, images, image_size, None, None)
    intrinsics = CameraIntrinsics(
        image_size[0], image_size[1], float(matrix[0, 0]), float(matrix[1, 1]), float(matrix[0, 2]),
        float(matrix[1, 2]),
    )
    return IntrinsicsCalibration(intrinsics, distortion.ravel(), float(rms))


def board_pose(
    corners: np.ndarray, intrinsics: CameraIntrinsics, distortion: np.ndarray | None = None,
    pattern: tuple[int, int] = PATTERN, square: float = SQUARE_SIZE,
) -> np.ndarray:
    """Board frame -> camera optical frame from detected corners (iterative PnP)."""
    ok, rvec, tvec = cv2.solvePnP(
        board_points(pattern, square), corners.reshape(-1, 1, 2).astype(np.float64), camera_matrix(intrinsics),
        np.zeros(5) if distortion is None else distortion, flags=cv2.SOLVEPNP_ITERATIVE,
    )
    if not ok:
        raise ValueError("solvePnP failed for the chessboard corners")
    return make_transform(cv2.Rodrigues(rvec)[0], tvec.ravel())


def calibrate_hand_eye(
    flange_to_base: Sequence[np.ndarray], board_to_camera: Sequence[np.ndarray], method: str = "tsai"
) -> HandEyeCalibration:
    """Solve AX = XB for the camera mounting from paired robot flange poses and board poses in the camera."""
    if method not in HAND_EYE_METHODS:
        raise ValueError(f"unknown hand-eye method {method!r}; expected one of {', '.join(HAND_EYE_METHODS)}")
    if len(flange_to_base) != len(board_to_camera) or len(flange_to_base) < 3:
        raise ValueError(
            f"hand-eye calibration needs >= 3 paired poses, got {len(flange_to_base)} flange and "
            f"{len(board_to_camera)} board poses"
        )
    rotation, translation = cv2.calibrateHandEye(
        [f[:3, :3] for f in flange_to_base], [f[:3, 3] for f in flange_to_base],
        [b[:3, :3] for b in board_to_camera], [b[:3, 3] for b in board_to_camera],
        method=HAND_EYE_METHODS[method],
    )
    camera_to_flange = make_transform(orthonormalize(rotation), translation.ravel())
    return calibrate_spread(camera_to_flange, flange_to_base, board_to_camera, method)


def hand_eye_from_images(
    flange_to_base: Sequence[np.ndarray], images: Sequence[np.ndarray], intrinsics: CameraIntrinsics,
    distortion: np.ndarray | None = None, method: str = "tsai",
) -> HandEyeCalibration:
    """Hand-eye calibration from the flange poses the arm reported and the board image taken at each; images
    where the board is not found are skipped (the result's num_poses says how many were used)."""
    flanges, boards = [], []
    for flange, image in zip(flange_to_base, images, strict=True):
        corners = find_chessboard(image)
        if corners is not None:
            flanges.append(flange)
            boards.append(board_pose(corners, intrinsics, distortion))
    return calibrate_hand_eye(flanges, boards, method)


def calibrate_intrinsics_pinhole(
    corner_sets: Sequence[np.ndarray], image_size: tuple[int, int],
    pattern: tuple[int, int] = PATTERN, square: float = SQUARE_SIZE,
) -> IntrinsicsCalibration:
    """Intrinsics with radial k1, k2 only (no tangential, no k3): views that all show the board in one part of
    the image leave the full distortion model unconstrained (k3 ran to +-7 on the simulator's views)."""
    if len(corner_sets) < 3:
        raise ValueError(f"intrinsics calibration needs at least 3 chessboard views, got {len(corner_sets)}")
    objects = [board_points(pattern, square)] * len(corner_sets)
    images = [c.reshape(-1, 1, 2).astype(np.float32) for c in corner_sets]
    flags = cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3
    rms, matrix, distortion, _, _ = cv2.calibrateCamera(objects, images, image_size, None, None, flags=flags)
    intrinsics = CameraIntrinsics(
        image_size[0], image_size[1], float(matrix[0, 0]), float(matrix[1, 1]), float(matrix[0, 2]),
        float(matrix[1, 2]),
    )
    return IntrinsicsCalibration(intrinsics, distortion.ravel(), float(rms))


@dataclass(frozen=True)
class BoardObservation:
    """One hand-eye sample: the flange pose the arm reported (FK of its measured joints) and the board's
    detected inner corners (N, 2 pixels) in the image taken there."""

    flange_to_base: np.ndarray
    corners: np.ndarray


@dataclass(frozen=True)
class HandEyeResult:
    """The calibration a mission checks: Tsai-Lenz's mounting refined on the reprojection error of every
    corner, the board's pose in the base frame, the corner reprojection RMS (px), and which samples were
    kept (the others disagreed with the rest)."""

    calibration: HandEyeCalibration
    tsai: HandEyeCalibration
    board_to_base: np.ndarray
    reprojection_rms: float
    kept: tuple[int, ...]

    def acceptable(self, max_reprojection: float = 1.0, min_poses: int = 10) -> bool:
        """Consistent board poses, small reprojection error, enough samples."""
        return self.calibration.acceptable(min_poses=min_poses) and self.reprojection_rms <= max_reprojection


def _project(points_camera: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    return np.column_stack([intrinsics.fx * points_camera[:, 0] / points_camera[:, 2] + intrinsics.cx,
                            intrinsics.fy * points_camera[:, 1] / points_camera[:, 2] + intrinsics.cy])


def _reprojection_residuals(params: np.ndarray, samples: Sequence[BoardObservation], intrinsics: CameraIntrinsics,
                            grid: np.ndarray) -> np.ndarray:
    mounting = make_transform(from_rotvec(params[:3]), params[3:6])
    board = make_transform(from_rotvec(params[6:9]), params[9:12])
    out = []
    for sample in samples:
        board_in_camera = invert(sample.flange_to_base @ mounting) @ board
        points = grid @ board_in_camera[:3, :3].T + board_in_camera[:3, 3]
        out.append((_project(points, intrinsics) - sample.corners).ravel())
    return np.concatenate(out)


def solve_hand_eye(
    samples: Sequence[BoardObservation], intrinsics: CameraIntrinsics, distortion: np.ndarray | None = None,
    method: str = "tsai", outlier_position: float = 0.005, outlier_rotation: float = np.radians(2.0),
) -> HandEyeResult:
    """Hand-eye calibration from flange poses and board corners: cv2.calibrateHandEye (Tsai-Lenz by default)
    on the PnP board poses; samples whose board lands farther than the outlier bounds from the others' median
    are dropped (a corner order flipped by glare, a board half hidden); then mounting and board pose are
    refined together on the reprojection error of every corner (scipy least squares), which the PnP
    poses' depth errors do not limit."""
    if distortion is not None and np.any(np.abs(distortion) > 0):
        samples = [BoardObservation(s.flange_to_base, cv2.undistortPoints(
            s.corners.reshape(-1, 1, 2).astype(np.float64), camera_matrix(intrinsics), distortion,
            P=camera_matrix(intrinsics)).reshape(-1, 2)) for s in samples]
    boards = [board_pose(s.corners, intrinsics) for s in samples]
    flanges = [s.flange_to_base for s in samples]
    first = calibrate_hand_eye(flanges, boards, method)
    in_base = [f @ first.camera_to_flange @ b for f, b in zip(flanges, boards, strict=True)]
    centre = np.median([b[:3, 3] for b in in_base], axis=0)
    mean_rotation = orthonormalize(sum(b[:3, :3] for b in in_base))
    kept = [k for k, b in enumerate(in_base)
            if np.linalg.norm(b[:3, 3] - centre) <= outlier_position
            and rotation_angle(mean_rotation.T @ b[:3, :3]) <= outlier_rotation]
    tsai = calibrate_hand_eye([flanges[k] for k in kept], [boards[k] for k in kept], method) \
        if len(kept) >= 3 and len(kept) < len(samples) else first
    kept_samples = [samples[k] for k in kept] if len(kept) >= 3 else list(samples)
    board0 = np.mean([f @ tsai.camera_to_flange @ b for f, b in zip(flanges, boards, strict=True)], axis=0)
    board0 = make_transform(orthonormalize(board0[:3, :3]), board0[:3, 3])
    grid = board_points().astype(float)
    start = np.concatenate([rotvec(tsai.camera_to_flange[:3, :3]), tsai.camera_to_flange[:3, 3],
                            rotvec(board0[:3, :3]), board0[:3, 3]])
    fit = least_squares(_reprojection_residuals, start, args=(kept_samples, intrinsics, grid), method="lm")
    mounting = make_transform(from_rotvec(fit.x[:3]), fit.x[3:6])
    board = make_transform(from_rotvec(fit.x[6:9]), fit.x[9:12])
    rms = float(np.sqrt(np.mean(fit.fun.reshape(-1, 2) ** 2) * 2))
    refined = calibrate_spread(mounting, [s.flange_to_base for s in kept_samples],
                               [board_pose(s.corners, intrinsics) for s in kept_samples], method + "+reprojection")
    return HandEyeResult(refined, tsai, board, rms, tuple(kept))


def calibrate_spread(camera_to_flange: np.ndarray, flange_to_base: Sequence[np.ndarray],
                     board_to_camera: Sequence[np.ndarray], method: str) -> HandEyeCalibration:
    """A HandEyeCalibration for a given mounting: the spread of the board's base-frame pose over the samples."""
    boards = [f @ camera_to_flange @ b for f, b in zip(flange_to_base, board_to_camera, strict=True)]
    positions = np.array([b[:3, 3] for b in boards])
    position_spread = float(np.sqrt(np.mean(np.sum((positions - positions.mean(axis=0)) ** 2, axis=1))))
    mean_rotation = orthonormalize(sum(b[:3, :3] for b in boards))
    rotation_spread = float(np.sqrt(np.mean([rotation_angle(mean_rotation.T @ b[:3, :3]) ** 2 for b in boards])))
    return HandEyeCalibration(camera_to_flange, method, position_spread, rotation_spread, len(boards))


def arc_camera_poses(
    target, count: int = 12, distance: float = 0.40, tilts: Sequence[float] = (np.radians(40.0), np.radians(25.0)),
    azimuth_span: tuple[float, float] = (np.radians(90.0), np.radians(270.0)), roll: float = np.radians(20.0),
) -> list[np.ndarray]:
    """`count` optical-frame poses (base frame) `distance` from `target` on an arc of azimuths (base-frame
    angles of the eye's horizontal offset), alternating tilts from the vertical and varied roll about the
    viewing axis, as Tsai-Lenz needs rotations about distinct axes. The arc keeps the eye between the robot
    and a board beside it: from the far side the camera looks back at the arm and the forearm hides the board.
    Tilts of 40 and 25 deg: at 25 / 15 deg the focal length came out 1-10 % off (nearly fronto-parallel views
    cannot tell focal length from distance) and the hand-eye error was 2-5x larger."""
    target = np.asarray(target, dtype=float)
    poses = []
    for k in range(count):
        azimuth = azimuth_span[0] + (azimuth_span[1] - azimuth_span[0]) * k / max(count - 1, 1)
        tilt = tilts[k % len(tilts)]
        side = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
        eye = target + distance * (np.cos(tilt) * np.array([0.0, 0.0, 1.0]) + np.sin(tilt) * side)
        z = (target - eye) / distance
        hint = np.array([-np.sin(azimuth), np.cos(azimuth), 0.0])
        x0 = hint - (hint @ z) * z
        x0 /= np.linalg.norm(x0)
        angle = roll * np.sin(2.5 * k)
        x = np.cos(angle) * x0 + np.sin(angle) * np.cross(z, x0)
        poses.append(make_transform(np.column_stack([x, np.cross(z, x), z]), eye))
    return poses


def calibration_camera_poses(
    board_to_base: np.ndarray, count: int = 12, distance: float = 0.40, tilt: float = np.radians(25.0),
    pattern: tuple[int, int] = PATTERN, square: float = SQUARE_SIZE,
) -> list[np.ndarray]:
    """`count` camera optical-frame poses (base frame) looking at the board centre from around it: rings at
    two tilts with rolls that differ, as Tsai-Lenz needs rotations about distinct axes."""
    centre = board_to_base @ np.array([(pattern[0] - 1) * square / 2, (pattern[1] - 1) * square / 2, 0.0, 1.0])
    normal = board_to_base[:3, 2]
    reference = board_to_base[:3, 0]
    poses = []
    for k in range(count):
        azimuth = 2 * np.pi * k / count
        elevation_tilt = tilt * (0.6 if k % 2 else 1.0)
        side = np.cos(azimuth) * reference + np.sin(azimuth) * np.cross(normal, reference)
        eye = centre[:3] + distance * (np.cos(elevation_tilt) * normal + np.sin(elevation_tilt) * side)
        z = centre[:3] - eye
        z /= np.linalg.norm(z)
        roll = np.radians(15.0) * np.sin(3 * azimuth)
        x0 = reference - (reference @ z) * z
        x0 /= np.linalg.norm(x0)
        y0 = np.cross(z, x0)
        x = np.cos(roll) * x0 + np.sin(roll) * y0
        poses.append(make_transform(np.column_stack([x, np.cross(z, x), z]), eye))
    return poses


def save_calibration(path: str | Path, calibration: CameraCalibration) -> None:
    """Write a calibration as YAML (metres, pixels, rotation as a 3x3 matrix)."""
    intr = calibration.intrinsics
    data = {
        "intrinsics": {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy,
                       "cx": intr.cx, "cy": intr.cy},
        "distortion": [float(v) for v in calibration.distortion],
        "camera_to_flange": {
            "translation_m": [float(v) for v in calibration.camera_to_flange[:3, 3]],
            "rotation": [[float(v) for v in row] for row in calibration.camera_to_flange[:3, :3]],
        },
        "reprojection_rms_px": float(calibration.reprojection_rms),
        "hand_eye_method": calibration.method,
    }
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))


def load_calibration(path: str | Path) -> CameraCalibration:
    """Read a calibration YAML written by `save_calibration`; raises CalibrationFileError with what is wrong."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise CalibrationFileError(f"{path}: cannot read calibration file ({error.strerror})") from error
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise CalibrationFileError(f"{path}:{where} is not valid YAML") from error
    if not isinstance(data, dict):
        raise CalibrationFileError(f"{path}: expected a mapping with intrinsics and camera_to_flange, found {type(data).__name__}")
    try:
        intr = data["intrinsics"]
        intrinsics = CameraIntrinsics(int(intr["width"]), int(intr["height"]), float(intr["fx"]), float(intr["fy"]),
                                      float(intr["cx"]), float(intr["cy"]))
        mount = data["camera_to_flange"]
        rotation = np.asarray(mount["rotation"], dtype=float)
        translation = np.asarray(mount["translation_m"], dtype=float)
        distortion = np.asarray(data.get("distortion", [0.0] * 5), dtype=float)
    except KeyError as error:
        raise CalibrationFileError(f"{path}: missing key {error.args[0]!r}") from error
    except (TypeError, ValueError) as error:
        raise CalibrationFileError(f"{path}: malformed value ({error})") from error
    if rotation.shape != (3, 3) or translation.shape != (3,):
        raise CalibrationFileError(
            f"{path}: camera_to_flange needs a 3x3 rotation and 3 translation values, found shapes "
            f"{rotation.shape} and {translation.shape}"
        )
    if abs(np.linalg.det(rotation) - 1.0) > 1e-3 or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-3):
        raise CalibrationFileError(f"{path}: camera_to_flange rotation is not a proper rotation matrix")
    return CameraCalibration(
        intrinsics, distortion, make_transform(orthonormalize(rotation), translation),
        float(data.get("reprojection_rms_px", 0.0)), str(data.get("hand_eye_method", "tsai")),
    )


def hand_eye_error(estimated: np.ndarray, true: np.ndarray) -> tuple[float, float]:
    """Translation (m) and rotation (rad) difference between two camera mountings."""
    delta = invert(true) @ estimated
    return float(np.linalg.norm(delta[:3, 3])), rotation_angle(delta[:3, :3])
