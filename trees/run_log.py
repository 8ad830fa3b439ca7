"""What a run hands its MCAP log: the latched parts at the start and, every tick, what changed in the world model.

The logger (logs/) is an observer of the engine; this feed is the one place that turns the world model, the robot
frames and the camera's captures into the logger's records, so nothing else in the run knows the log exists.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from world_model.state import WorldModel


@dataclass
class RunLogFeed:
    """Feeds one run's logger: `start` writes the latched channels, `feed` (every tick) what changed since."""

    logger: Any
    robot_frames: Any = None
    injector_reports: bool = False
    _logged_failures: int = 0
    _logged_faults: int = 0
    _logged_choices: int = 0
    _logged_grasp: Any = None
    _world_signature: Any = None

    def start(self, tree: Any, kinematics: Any, now: float, camera: Any = None, fault_injector: Any = None) -> None:
        """The latched parts of the log (tree, URDF, static frames, camera mounting) and the live hooks."""
        from logs.records import Transform
        from world_model.robot.kinematics import URDF_PATH

        logger = self.logger
        logger.log_tree(tree)
        logger.log_robot_description(URDF_PATH.read_text(encoding="utf-8"))
        mounting = camera.mounting() if camera is not None else np.eye(4)
        optical = pose_record(mounting)
        self.robot_frames = RobotFrames(kinematics)
        logger.log_transforms(now, [*self.robot_frames.static, Transform(
            "link_6", "camera_color_optical_frame", optical.position, optical.orientation)], static=True)
        if fault_injector is not None:  # with a fault plan the injector reports to the logger itself
            fault_injector.injector.add_observer(logger)
            self.injector_reports = True
        if camera is not None:
            camera.logger = logger

    def feed(self, world: WorldModel, joint_names: tuple[str, ...]) -> None:
        """Hand the logger what changed since the last tick; the logger throttles the periodic channels."""
        logger, robot = self.logger, world.robot
        if logger.log_joint_state(robot.time, joint_names, robot.joints.tolist()):
            # FK only runs when the logger's /tf throttle is due (the frames are computed on first use).
            logger.log_transforms(robot.time, LazyFrames(self.robot_frames, robot.joints, robot.gripper_width))
        history = world.failures.history
        for failure in history[self._logged_failures:]:
            logger.on_failure(failure)
        self._logged_failures = len(history)
        if not self.injector_reports:  # with a fault plan the injector reports to the logger itself
            faults = world.failures.faults
            for fault in faults[self._logged_faults:]:
                logger.on_fault(fault)
            self._logged_faults = len(faults)
        choices = world.plan.choices
        for choice in choices[self._logged_choices:]:
            logger.log_placement(robot.time, decision_record(choice))
        self._logged_choices = len(choices)
        grasp = world.plan.grasp
        if grasp is not None and grasp is not self._logged_grasp:
            logger.log_grasp_plan(robot.time, grasp_record(grasp, joint_names))
        self._logged_grasp = grasp
        placed, estimates = world.assembly.placed, world.pieces.estimates
        # Estimates are replaced, never edited, on each detection: identity + location tells a change cheaply.
        signature = (len(placed), tuple((id(e), e.location) for e in estimates.values()))
        if signature != self._world_signature:
            self._world_signature = signature
            logger.log_world(robot.time, world_snapshot(world))


def decision_record(choice: Any) -> Any:
    """The log record of a placement choice."""
    from logs.records import PlacementDecision
    from world_model.puzzle.pieces import piece_by_name
    from world_model.puzzle.rotations import normalize, orientations

    shape = normalize(choice.cells)
    orientation = orientations(piece_by_name(choice.letter).cells).index(shape)
    anchor = tuple(int(min(c[k] for c in choice.cells)) for k in range(3))
    return PlacementDecision(choice.letter, orientation, anchor, choice.chooser, max(choice.action, 0))


class RobotFrames:
    """The robot's frames as robot_state_publisher gives them, each relative to its URDF parent (so a URDF
    viewer fed /robot_description places every link): fixed joints once on /tf_static, the arm and finger
    joints on /tf. A joint's transform is origin @ Rz(q) (or a finger's slide), so no FK chain is needed."""

    def __init__(self, kinematics: Any) -> None:
        from scipy.spatial.transform import Rotation

        from logs.records import Transform

        joints = kinematics.chain.joints
        self.static = [Transform(j.parent, link, tuple(j.origin[:3, 3].tolist()),
                                 tuple(Rotation.from_matrix(j.origin[:3, :3]).as_quat().tolist()))
                       for link, j in joints.items() if j.kind == "fixed"]
        arm = [(link, j) for link, j in joints.items() if j.kind in ("revolute", "continuous")]
        fingers = [(link, j) for link, j in joints.items() if j.kind == "prismatic"]
        self._arm_names = tuple((j.parent, link) for link, j in arm)
        self._arm_index = np.array([j.arm_index for _, j in arm])
        self._arm_xyz = [tuple(j.origin[:3, 3].tolist()) for _, j in arm]
        self._arm_quat = Rotation.from_matrix(np.array([j.origin[:3, :3] for _, j in arm])).as_quat()
        self._fingers = [(j.parent, link, j.origin[:3, 3], j.origin[:3, :3] @ j.axis,
                          tuple(Rotation.from_matrix(j.origin[:3, :3]).as_quat().tolist())) for link, j in fingers]

    def transforms(self, q: np.ndarray, gripper_width: float) -> list:
        """The moving joints' Transform records at joint positions q (rad) and the gripper opening (m)."""
        from logs.records import Transform

        half = 0.5 * np.asarray(q, dtype=float)[self._arm_index]
        s, c = np.sin(half), np.cos(half)
        x, y, z, w = self._arm_quat.T
        # origin quaternion times a turn about z: (x c + y s, y c - x s, z c + w s, w c - z s)
        quats = np.stack([x * c + y * s, y * c - x * s, z * c + w * s, w * c - z * s], axis=1).tolist()
        out = [Transform(parent, child, xyz, tuple(quat))
               for (parent, child), xyz, quat in zip(self._arm_names, self._arm_xyz, quats, strict=True)]
        slide = gripper_width / 2.0
        for parent, child, origin, direction, quat in self._fingers:
            out.append(Transform(parent, child, tuple((origin + slide * direction).tolist()), quat))
        return out


class LazyFrames(Sequence):
    """The robot frames of one joint state, computed only if the logger's /tf throttle asks for them."""

    def __init__(self, frames: RobotFrames, q: np.ndarray, gripper_width: float) -> None:
        self._source = (frames, q, gripper_width)
        self._items: list | None = None

    def _resolved(self) -> list:
        if self._items is None:
            frames, q, width = self._source
            self._items = frames.transforms(q, width)
        return self._items

    def __len__(self) -> int:
        return len(self._resolved())

    def __getitem__(self, index: Any) -> Any:
        return self._resolved()[index]


class LoggedCamera:
    """The cell's camera with every capture the skills make handed to the run log (the logger throttles it);
    no frame is rendered for the log alone."""

    def __init__(self, inner: Any, clock: Any) -> None:
        self.inner = inner
        self.clock = clock
        self.logger: Any = None

    @property
    def intrinsics(self) -> Any:
        """The wrapped camera's intrinsics."""
        return self.inner.intrinsics

    def mounting(self) -> np.ndarray:
        """The wrapped camera's optical frame in the flange frame."""
        return self.inner.mounting()

    def capture(self) -> Any:
        """One frame from the wrapped camera, also offered to the log."""
        frame = self.inner.capture()
        if self.logger is not None:
            self.logger.log_camera(self.clock.now(), frame.rgb, frame.depth, self.inner.intrinsics)
        return frame

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def pose_record(matrix: np.ndarray) -> Any:
    """A 4x4 pose as the log's Pose record (position, xyzw quaternion)."""
    from scipy.spatial.transform import Rotation

    from logs.records import Pose

    return Pose(tuple(matrix[:3, 3].tolist()), tuple(Rotation.from_matrix(matrix[:3, :3]).as_quat().tolist()))


def grasp_record(grasp: Any, joint_names: tuple[str, ...]) -> Any:
    """The log record of world.plan.grasp: pick/place TCP poses, width and the two joint goals."""
    from logs.records import GraspPlanRecord

    return GraspPlanRecord(
        piece=grasp.letter, kind="regrasp" if grasp.regrasps else "grasp", feasible=True, reason=grasp.note,
        pick_pose=pose_record(grasp.pick_tcp), place_pose=pose_record(grasp.place_tcp),
        grasp_width=float(grasp.width), joint_names=tuple(joint_names),
        waypoints=(tuple(np.asarray(grasp.pick_joints, dtype=float).tolist()),
                   tuple(np.asarray(grasp.place_joints, dtype=float).tolist())))


def track_record(estimate: Any) -> Any:
    """A piece estimate as a log track: the pose is the cube centroid with the rotation that best maps the
    piece's canonical cells onto the estimated cube centres (same order), and the 6x6 covariance."""
    from scipy.spatial.transform import Rotation

    from logs.records import PieceTrack, Pose
    from world_model.puzzle.pieces import piece_by_name

    centres = np.asarray(estimate.cube_centres, dtype=float)
    centroid = centres.mean(axis=0)
    cells = np.array(piece_by_name(estimate.letter).cells, dtype=float) * estimate.cube_size
    if len(cells) == len(centres):
        rotation, _ = Rotation.align_vectors(centres - centroid, cells - cells.mean(axis=0))
        quat = tuple(rotation.as_quat().tolist())
    else:
        quat = (0.0, 0.0, 0.0, 1.0)
    return PieceTrack(estimate.letter, estimate.location.value, Pose(tuple(centroid.tolist()), quat),
                      tuple(np.asarray(estimate.covariance, dtype=float).ravel().tolist()),
                      float(estimate.last_seen))


def world_snapshot(world: WorldModel) -> Any:
    """The log's WorldSnapshot of the world model: target, placed pieces (with orientation index), tracks."""
    from logs.records import PlacedPiece, WorldSnapshot
    from world_model.puzzle.pieces import piece_by_name
    from world_model.puzzle.rotations import normalize, orientations

    placed = []
    for piece in world.assembly.placed:
        shape = normalize(piece.cells)
        options = orientations(piece_by_name(piece.letter).cells)
        placed.append(PlacedPiece(piece.letter, options.index(shape) if shape in options else -1,
                                  tuple(piece.cells)))
    tracks = tuple(track_record(e) for _, e in sorted(world.pieces.estimates.items()))
    return WorldSnapshot(world.assembly.figure_name, tuple(world.assembly.figure_cells), tuple(placed), tracks)
