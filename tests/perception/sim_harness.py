"""Test/benchmark harness around the MuJoCo simulator (drivers.sim): put the wrist camera where perception
wants it (IK, then the joints are set directly: no motion is simulated), capture 5-frame bursts, run
hand-eye calibration on the scene's chessboard at reachable flange poses, place pieces into the
assembly, and read ground truth in perception's conventions. Ground truth is read here only to score.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from dataclasses import dataclass

import mujoco
import numpy as np

from drivers.sim.backend import SimBackend, make_sim
from drivers.sim.calibration_board import BOARD_CENTER
from skills.nodes.observers import placed_boxes
from skills.perception.calibration import (
    BoardObservation,
    HandEyeCalibration,
    arc_camera_poses,
    find_chessboard,
    solve_hand_eye,
)
from skills.perception.depth_filter import clean_burst
from skills.perception.rigid import invert, make_transform
from skills.perception.viewpoints import REACHABLE_AZIMUTHS, inspection_poses
from skills.perception.views import DepthView
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import piece_by_name
from world_model.robot.kinematics import TCP_OFFSET, M0609Kinematics

FLANGE_TO_TCP = make_transform(np.eye(3), [0.0, 0.0, TCP_OFFSET])
HOME = np.deg2rad([0.0, 0.0, 90.0, 0.0, 90.0, 0.0])


def orbit_poses(centre, count: int, distance: float = 0.55, tilt_deg: float = 30.0,
                azimuths=REACHABLE_AZIMUTHS, top_offsets=((0.0, 0.0),)):
    """The perceive skill's inspection views (skills.perception.viewpoints) around `centre`."""
    return inspection_poses(centre, count, distance, tilt_deg, azimuths, top_offsets)


@dataclass
class SimCell:
    """One randomised simulated episode with the robot model used to reach camera poses."""

    sim: SimBackend
    kinematics: M0609Kinematics

    @classmethod
    def create(cls, seed: int, randomize: bool = True, kinematics: M0609Kinematics | None = None) -> SimCell:
        """A fresh seeded episode."""
        return cls(make_sim(seed, randomize=randomize), kinematics or M0609Kinematics())

    def close(self) -> None:
        """Free the renderer."""
        self.sim.close()

    def flange_pose(self) -> np.ndarray:
        """Flange pose from the measured joints through the robot model (what a skill would compute)."""
        return self.kinematics.fk(self.sim.arm.joint_positions(), "link_6")

    def move_flange(self, flange: np.ndarray) -> bool:
        """Set the arm's joints to reach a flange pose (nearest solution to home); False if unreachable."""
        solutions = self.kinematics.ik(flange @ FLANGE_TO_TCP, reference_q=HOME)
        if not solutions:
            return False
        q = min(solutions, key=lambda s: float(np.linalg.norm(s.q - HOME))).q
        world = self.sim.world
        world.data.qpos[world.arm_qpos_adr] = q
        world.data.qvel[world.arm_dof_adr] = 0.0
        mujoco.mj_forward(world.model, world.data)
        return True

    def view(self, camera_to_base: np.ndarray, mounting: np.ndarray, frames: int = 5) -> DepthView | None:
        """Move so that the camera (believed mounted at `mounting`) sits at `camera_to_base`, capture a burst,
        filter it, and return it with the pose perception would believe (FK x mounting)."""
        if not self.move_flange(camera_to_base @ invert(mounting)):
            return None
        captures = [self.sim.camera.capture() for _ in range(frames)]
        depth, rgb = clean_burst([c.depth for c in captures], [c.rgb for c in captures])
        return DepthView(depth, rgb, self.sim.camera.intrinsics, self.flange_pose() @ mounting)

    def views(self, poses, mounting: np.ndarray) -> list[DepthView]:
        """Filtered views from each reachable pose."""
        return [v for v in (self.view(p, mounting) for p in poses) if v is not None]

    def true_mounting(self) -> np.ndarray:
        """Ground truth: the camera optical frame in the flange frame."""
        return self.sim.ground_truth().camera_mounting

    def hand_eye(self, rng: np.random.Generator | None = None, count: int = 12) -> HandEyeCalibration:
        """Hand-eye calibration from `count` robot poses above the scene's chessboard (drivers.sim's
        calibration_board), with the board found in the simulator's own rendered frames: the calibrate skill's
        views and solver (skills.perception.calibration.solve_hand_eye). `rng` is unused (kept for callers)."""
        del rng
        gt = self.sim.ground_truth()
        nominal = self.sim.camera.mounting()
        samples = []
        for camera in arc_camera_poses([*BOARD_CENTER, gt.table_z], count + 4):
            if len(samples) == count or not self.move_flange(camera @ invert(nominal)):
                continue
            corners = find_chessboard(self.sim.camera.capture().rgb)
            if corners is not None:
                samples.append(BoardObservation(self.flange_pose(), corners))
        return solve_hand_eye(samples, self.sim.camera.intrinsics).calibration

    def piece_poses(self) -> dict[str, np.ndarray]:
        """Ground truth in perception's convention: model frame at the centroid of the piece's cubes."""
        gt = self.sim.ground_truth()
        result = {}
        for letter, pose in gt.piece_poses.items():
            size = gt.domain.pieces[letter].cube_size
            centroid = np.mean(np.asarray(piece_by_name(letter).cells, float), axis=0) * size
            result[letter] = pose @ make_transform(np.eye(3), centroid)
        return result

    def set_piece_pose(self, letter: str, model_pose: np.ndarray) -> None:
        """Teleport a piece (pose in perception's convention) without simulating physics."""
        gt = self.sim.ground_truth()
        size = gt.domain.pieces[letter].cube_size
        centroid = np.mean(np.asarray(piece_by_name(letter).cells, float), axis=0) * size
        sim_pose = model_pose @ make_transform(np.eye(3), -centroid)
        world = self.sim.world
        adr = world.model.joint(f"piece_{letter}_free").qposadr[0]
        from scipy.spatial.transform import Rotation

        x, y, z, w = Rotation.from_matrix(sim_pose[:3, :3]).as_quat()
        world.data.qpos[adr : adr + 3] = sim_pose[:3, 3]
        world.data.qpos[adr + 3 : adr + 7] = (w, x, y, z)
        mujoco.mj_forward(world.model, world.data)

    def table_z(self) -> float:
        """Ground truth: the table top height in this episode."""
        return self.sim.ground_truth().table_z


def _piece_cubes(cell: SimCell, letter: str, pose: np.ndarray) -> list:
    # The piece's cubes as python-fcl boxes at a model pose (perception's convention: origin at the centroid).
    import fcl

    size = cell.sim.ground_truth().domain.pieces[letter].cube_size
    cells = np.asarray(piece_by_name(letter).cells, float) * size
    centres = (cells - cells.mean(axis=0)) @ pose[:3, :3].T + pose[:3, 3]
    return [fcl.CollisionObject(fcl.Box(size, size, size), fcl.Transform(pose[:3, :3], c)) for c in centres]


def _gap(first: list, second: list) -> float:
    import fcl

    return min(fcl.distance(a, b, fcl.DistanceRequest(), fcl.DistanceResult()) for a in first for b in second)


def push_together(cell: SimCell, rng, skip: str | None, gap: float = 0.0005) -> tuple[str, str] | None:
    """Touching pieces, as the issue expects them: a random piece (not `skip`) is slid in the table plane
    towards its nearest neighbour until some piece is within `gap` of it (python-fcl distance between the
    cubes, so the pieces never interpenetrate). Returns the two letters in contact, or None if it slid past."""
    poses = cell.piece_poses()
    letters = [k for k in sorted(poses) if k != skip]
    mover = letters[int(rng.integers(len(letters)))]
    others = [k for k in poses if k != mover]
    target = min(others, key=lambda k: np.linalg.norm(poses[k][:2, 3] - poses[mover][:2, 3]))
    direction = np.array([*(poses[target][:2, 3] - poses[mover][:2, 3]), 0.0])
    direction /= np.linalg.norm(direction)
    fixed = {k: _piece_cubes(cell, k, poses[k]) for k in others}
    pose = poses[mover].copy()
    for _ in range(40):
        gaps = {k: _gap(_piece_cubes(cell, mover, pose), cubes) for k, cubes in fixed.items()}
        nearest = min(gaps, key=gaps.get)
        if gaps[nearest] <= 2 * gap:
            cell.set_piece_pose(mover, pose)
            return mover, nearest
        # Moving by less than the clearance can never make two pieces overlap.
        pose[:3, 3] += direction * max(gaps[nearest] - gap, 0.0002)
        if np.linalg.norm(pose[:2, 3] - poses[mover][:2, 3]) > 0.15:
            break
    return None


STAGING_CENTRE = (*DEFAULT_LAYOUT.staging.center, 0.0)

# The observer's boxes for the empty fixture (its two walls, base frame), left out of a search of the footprint.
EMPTY_FIXTURE_BOXES = placed_boxes(DEFAULT_LAYOUT, np.zeros((0, 3)))


def orthonormal_pose(pose: np.ndarray) -> np.ndarray:
    """`pose` with its rotation made exactly orthonormal (camera poses copied from a log to four decimals)."""
    u, _, vt = np.linalg.svd(pose[:3, :3])
    return make_transform(u @ vt, pose[:3, 3])
