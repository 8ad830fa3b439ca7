"""Looking at the cell: the TCP pose that puts the wrist camera above a point, and turning observations into
world-model piece estimates."""

from __future__ import annotations

import numpy as np

from skills.nodes.cell import Cell, PieceObservation, View
from skills.nodes.geometry import top_down_pose
from world_model.robot.tooling import RG2
from world_model.state import MapSection, PieceEstimate, PieceLocation, PiecesSection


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
                     letters: tuple[str, ...]) -> tuple[str, ...]:
    """Replace the estimates of the observed pieces (on the table); pieces of `letters` not seen become
    UNKNOWN. Returns the letters seen."""
    seen = []
    for obs in observations:
        if obs.letter not in letters:
            continue
        pieces.estimates[obs.letter] = PieceEstimate(obs.letter, np.asarray(obs.cube_centres, dtype=float),
                                                     np.asarray(obs.covariance, dtype=float), now,
                                                     PieceLocation.ON_TABLE, obs.cube_size)
        seen.append(obs.letter)
    for letter in letters:
        if letter not in seen and letter in pieces.estimates:
            pieces.estimates[letter].location = PieceLocation.UNKNOWN
    return tuple(sorted(seen))
