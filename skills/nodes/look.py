"""Looking at the cell: the TCP pose that puts the wrist camera above a point, and turning observations into
world-model piece estimates."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from skills.nodes.cell import Cell, PieceObservation, View
from skills.nodes.geometry import top_down_pose
from skills.perception.fusion import fuse_detection, predicted_covariance
from world_model.cell_layout import CellLayout
from world_model.robot.tooling import RG2
from world_model.state import MapSection, PieceEstimate, PieceLocation, PiecesSection

RESTING = (PieceLocation.ON_TABLE, PieceLocation.ON_STAND)  # where a detection refines the track


def camera_mounting(cell: Cell, world_map: MapSection) -> np.ndarray:
    """The camera optical frame in the flange frame: the run's calibration once installed, else the camera's
    stored mounting."""
    return np.asarray(world_map.camera_mounting, dtype=float) if world_map.calibrated else cell.camera.mounting()


def view_tcp(cell: Cell, target_xy: tuple[float, float], camera_height: float,
             mounting: np.ndarray | None = None) -> np.ndarray:
    """A top-down TCP pose whose camera optical centre sits `camera_height` above `target_xy`."""
    tcp = top_down_pose(np.zeros(3), 0.0)
    flange_in_tcp = np.eye(4)
    flange_in_tcp[2, 3] = -RG2.flange_to_tcp
    camera_in_tcp = flange_in_tcp @ (cell.camera.mounting() if mounting is None else mounting)
    offset = tcp[:3, :3] @ camera_in_tcp[:3, 3]
    want = np.array([target_xy[0], target_xy[1], cell.layout.table_height + camera_height])
    tcp[:3, 3] = want - offset
    return tcp


def capture_view(cell: Cell, mounting: np.ndarray | None = None) -> View:
    """One frame with the camera pose from the measured joints and the mounting (default: the camera's)."""
    frame = cell.camera.capture()
    flange = cell.kin().fk(cell.arm.joint_positions(), "link_6")
    return View(frame, flange @ (cell.camera.mounting() if mounting is None else mounting), cell.camera.intrinsics)


def update_estimates(pieces: PiecesSection, observations: list[PieceObservation], now: float,
                     letters: tuple[str, ...], layout: CellLayout | None = None) -> tuple[str, ...]:
    """Fuse each observation into its piece's track (a Kalman update of the stored estimate; a piece that was
    not resting, or that moved, starts afresh) and store it as a NEW estimate object (the run log notices
    changes by identity). Pieces of `letters` not seen become UNKNOWN. Returns the letters seen."""
    seen = []
    for obs in observations:
        if obs.letter not in letters:
            continue
        prior = pieces.estimates.get(obs.letter)
        resting = prior is not None and prior.location in RESTING
        fused = fuse_detection(obs.letter, obs.cube_size, prior.cube_centres if resting else None,
                               prior.covariance if resting else None, prior.last_seen if resting else now,
                               obs.cube_centres, obs.covariance, now)
        pieces.estimates[obs.letter] = PieceEstimate(obs.letter, fused.cube_centres, fused.covariance, now,
                                                     resting_location(obs.cube_centres, obs.cube_size, layout),
                                                     obs.cube_size)
        seen.append(obs.letter)
    for letter in letters:
        if letter not in seen and letter in pieces.estimates:
            pieces.estimates[letter] = replace(pieces.estimates[letter], location=PieceLocation.UNKNOWN)
    return tuple(sorted(seen))


def jumped_letters(pieces: PiecesSection, observations: list[PieceObservation], now: float) -> tuple[str, ...]:
    """Letters whose detection the track's gate rejects against a resting prior: the piece moved, or this
    capture's pose is wrong (a noisy reading); only a second look tells them apart."""
    jumped = []
    for obs in observations:
        prior = pieces.estimates.get(obs.letter)
        if prior is None or prior.location not in RESTING:
            continue
        fused = fuse_detection(obs.letter, obs.cube_size, prior.cube_centres, prior.covariance, prior.last_seen,
                               obs.cube_centres, obs.covariance, now)
        if fused.restarted:
            jumped.append(obs.letter)
    return tuple(sorted(jumped))


def resting_location(centres: np.ndarray, cube_size: float, layout: CellLayout | None) -> PieceLocation:
    """ON_STAND when the piece's lowest cubes sit on the regrasp stand's top, else ON_TABLE."""
    if layout is None:
        return PieceLocation.ON_TABLE
    centres = np.asarray(centres, dtype=float)
    stand = layout.regrasp_stand
    bottom = float(np.min(centres[:, 2])) - cube_size / 2
    centre = centres.mean(axis=0)
    on_top = abs(bottom - stand.top_z(layout.table_height)) < 0.02
    over = (abs(centre[0] - stand.center[0]) < stand.size[0] / 2 + cube_size
            and abs(centre[1] - stand.center[1]) < stand.size[1] / 2 + cube_size)
    return PieceLocation.ON_STAND if on_top and over else PieceLocation.ON_TABLE


def estimate_sigmas(estimate: PieceEstimate, now: float) -> tuple[float, float]:
    """Largest position (m) and rotation (rad) standard deviations of an estimate predicted to `now`."""
    covariance = predicted_covariance(estimate.covariance, now - estimate.last_seen)
    return (float(np.sqrt(np.max(np.linalg.eigvalsh(covariance[:3, :3])))),
            float(np.sqrt(np.max(np.linalg.eigvalsh(covariance[3:, 3:])))))
