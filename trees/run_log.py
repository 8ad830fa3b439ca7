"""What a run hands its MCAP log: the latched parts at the start and, every tick, what changed in the world model.

The logger (logs/) is an observer of the engine; this feed is the one place that turns the world model, the robot
frames and the camera's captures into the logger's records, so nothing else in the run knows the log exists.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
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
    _world_signature: tuple | None = None
    _tracks: dict = field(default_factory=dict)
    _observing: bool = False
    _logged_map: Any = None
    _world: WorldModel | None = None
    _joint_names: tuple[str, ...] = ()

    def start(self, tree: Any, kinematics: Any, now: float, camera: Any = None, fault_injector: Any = None) -> None:
        """The latched parts of the log (tree, URDF, static frames, camera mounting) and the live hooks."""
        from logs.records import Transform
        from world_model.robot.kinematics import URDF_PATH

        logger = self.logger
        logger.log_tree(tree)
        logger.log_robot_description(URDF_PATH.read_text(encoding="utf-8"))
        logger.capture_logging("soma")  # anything the run logs through Python's logging goes to /rosout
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
        if hasattr(tree, "add_observer"):  # after every tick, so the last tick's changes are logged too
            tree.add_observer(self)
            self._observing = True

    def feed(self, world: WorldModel, joint_names: tuple[str, ...]) -> None:
        """Before a tick: the robot state (the logger throttles it) and, unless the feed observes the tree's
        ticks, what changed in the world model since the last tick."""
        logger, robot = self.logger, world.robot
        self._world, self._joint_names = world, joint_names
        q = robot.joints.tolist()  # a copy: the frames are computed later, at the logger's next flush
        frames, width = self.robot_frames, float(robot.gripper_width)
        # A callable: the frames are computed only if the logger's /tf throttle lets the message through.
        logger.log_robot_state(robot.time, joint_names, q, lambda: frames.frame_set(q, width))
        if not self._observing:
            self._changes(world, joint_names, robot.time)

    def on_tick(self, event: Any) -> None:
        """After a tick (engine observer): what the tick changed in the world model."""
        if self._world is not None:
            self._changes(self._world, self._joint_names, event.time)

    def _changes(self, world: WorldModel, joint_names: tuple[str, ...], now: float) -> None:
        """Failures, faults, placements, grasp plans and world snapshots new since the last call."""
        logger = self.logger
        history = world.failures.history
        if len(history) > self._logged_failures:
            for failure in history[self._logged_failures:]:
                logger.on_failure(failure)
            self._logged_failures = len(history)
        faults = world.failures.faults
        if not self.injector_reports and len(faults) > self._logged_faults:  # else the injector reports them
            for fault in faults[self._logged_faults:]:
                logger.on_fault(fault)
            self._logged_faults = len(faults)
        choices = world.plan.choices
        if len(choices) > self._logged_choices:
            for choice in choices[self._logged_choices:]:
                logger.log_placement(now, decision_record(choice))
            self._logged_choices = len(choices)
        grasp = world.plan.grasp
        if grasp is not None and grasp is not self._logged_grasp:
            logger.log_grasp_plan(now, grasp_record(grasp, joint_names))
        self._logged_grasp = grasp
        points = world.map.points
        # The map is replaced when perception registers a view; the logger throttles it to map_hz.
        if points is not self._logged_map and len(points) and logger.log_map(now, points):
            self._logged_map = points
        placed, estimates = world.assembly.placed, world.pieces.estimates
        # Estimates are replaced, never edited, on each detection: identity + location tells a change cheaply.
        # The signature holds the objects themselves, so a new estimate cannot reuse a freed one's id.
        signature = (*placed, *estimates.values(), *[e.location for e in estimates.values()])
        if self._world_signature is None or not _same_objects(signature, self._world_signature):
            self._world_signature = signature
            logger.log_world(now, world_snapshot(world, self._tracks))


def decision_record(choice: Any) -> Any:
    """The log record of a placement choice."""
    from logs.records import PlacementDecision
    from world_model.puzzle.pieces import piece_by_name
    from world_model.puzzle.rotations import normalize, orientations

    shape = normalize(choice.cells)
    orientation = orientations(piece_by_name(choice.letter).cells).index(shape)
    anchor = tuple(int(min(c[k] for c in choice.cells)) for k in range(3))
    # Q-value, mask size and alternatives are logged as soon as the chooser's record carries them.
    candidates = tuple((int(a), float(q)) for a, q in getattr(choice, "candidates", ()))
    return PlacementDecision(choice.letter, orientation, anchor, choice.chooser, max(choice.action, 0),
                             float(getattr(choice, "q_value", math.nan)), int(getattr(choice, "mask_size", 0)),
                             candidates)


def _same_objects(a: tuple, b: tuple) -> bool:
    """Whether two tuples hold the very same objects (identity, not equality: estimates hold arrays)."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):  # noqa: B905 - same length checked above
        if x is not y:
            return False
    return True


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
        moving = arm + fingers
        self.parents = tuple(j.parent for _, j in moving)
        self.children = tuple(link for link, _ in moving)
        # Per arm joint: its index in q, its origin's translation and quaternion (x, y, z, w); per finger: the
        # origin's translation, the slide direction in the parent frame and the fixed quaternion.
        self._arm = [(j.arm_index, tuple(j.origin[:3, 3].tolist()),
                      tuple(Rotation.from_matrix(j.origin[:3, :3]).as_quat().tolist())) for _, j in arm]
        self._fingers = [(tuple(j.origin[:3, 3].tolist()), tuple((j.origin[:3, :3] @ j.axis).tolist()),
                          tuple(Rotation.from_matrix(j.origin[:3, :3]).as_quat().tolist())) for _, j in fingers]

    def frame_set(self, q: Sequence[float] | np.ndarray, gripper_width: float) -> Any:
        """The moving joints' frames at joint positions q (rad) and the gripper opening (m), as one FrameSet."""
        from logs.records import FrameSet

        # Plain floats, not numpy: for 8 frames the array calls cost more than the arithmetic (4x, measured).
        angles = q.tolist() if isinstance(q, np.ndarray) else list(q)
        rows = []
        for index, (tx, ty, tz), (x, y, z, w) in self._arm:
            half = 0.5 * angles[index]
            c, s = math.cos(half), math.sin(half)
            # origin quaternion times a turn about z
            rows.append((tx, ty, tz, x * c + y * s, y * c - x * s, z * c + w * s, w * c - z * s))
        slide = gripper_width / 2.0
        for (ox, oy, oz), (dx, dy, dz), quat in self._fingers:
            rows.append((ox + slide * dx, oy + slide * dy, oz + slide * dz, *quat))
        return FrameSet(self.parents, self.children, rows)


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
        piece=grasp.letter, kind="regrasp" if grasp.regrasps or getattr(grasp, "kind", "") == "flip" else "grasp",
        feasible=True, reason=grasp.note,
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


def world_snapshot(world: WorldModel, tracks: dict | None = None) -> Any:
    """The log's WorldSnapshot of the world model: target, placed pieces (with orientation index), tracks.
    `tracks` (letter -> (estimate, location, record)) keeps the records of estimates that did not change."""
    from logs.records import PlacedPiece, WorldSnapshot
    from world_model.puzzle.pieces import piece_by_name
    from world_model.puzzle.rotations import normalize, orientations

    placed = []
    for piece in world.assembly.placed:
        shape = normalize(piece.cells)
        options = orientations(piece_by_name(piece.letter).cells)
        placed.append(PlacedPiece(piece.letter, options.index(shape) if shape in options else -1,
                                  tuple(piece.cells)))
    cache = {} if tracks is None else tracks
    records = []
    for letter, estimate in sorted(world.pieces.estimates.items()):
        kept = cache.get(letter)
        if kept is None or kept[0] is not estimate or kept[1] is not estimate.location:
            kept = cache[letter] = (estimate, estimate.location, track_record(estimate))
        records.append(kept[2])
    return WorldSnapshot(world.assembly.figure_name, tuple(world.assembly.figure_cells), tuple(placed),
                         tuple(records))
