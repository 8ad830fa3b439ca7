"""The pick-and-place planner: from a piece lying on the table to its target placement, with the regrasps
the target orientation needs, every motion checked by the singularity guard and the collision scene.

Steps of one transfer: joint move to above the pick, straight descent, close, straight lift, joint move to
above the place, straight descent, open, straight retreat. A plan is a list of transfers (regrasps first,
then the insertion). The guarded planner tries, per key pose, every IK branch (nearest first), splits a
joint move through an intermediate waypoint when every direct one fails, and falls back to sequences with
more regrasps when a shorter one cannot be executed. `plan_naive` is the baseline: one IK solution (the nearest
to the current joints), no guard, no collision checks, no regrasp, first grasp, hardware limits only.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from skills.motion.cartesian import straight_line
from skills.motion.grasps import CUBE, RELEASE_GAP, Grasp, top_down_grasps
from skills.motion.insertion import insertion_grasps
from skills.motion.regrasp import regrasp_sequences, target_classes, tilted_places
from skills.motion.singularity_guard import (
    GuardAction,
    GuardConfig,
    GuardDecision,
    joint_move_violations,
    violations,
)
from skills.motion.trajectory import JointTrajectory, time_parameterize
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.puzzle.pieces import piece_by_name
from world_model.puzzle.rotations import ROTATIONS, normalize, orientations, rotate
from world_model.robot.collision_scene import CollisionScene, CubeSet
from world_model.robot.kinematics import M0609Kinematics, solution_space
from world_model.robot.posx import rot_z

Cell = tuple[int, int, int]
APPROACH = 0.08  # m above a pick or place pose where straight moves start and end
LINE_SPEED_SCALE = 0.3  # straight moves near the pieces run at 30 % of the joint limits
SPLIT_LIFT = 0.10  # m: an intermediate waypoint is raised this much above the midpoint of a joint move
MAX_REGRASP_ATTEMPTS = 12  # tilted-place poses tried per regrasp before the sequence is given up
STAND_YAWS = (0.0, math.pi / 2, math.pi, -math.pi / 2)  # the square stand's four sides, all tried per tilted place


@dataclass(frozen=True, slots=True)
class PieceOnTable:
    """A piece lying on the table (or on the regrasp stand): its rotation (index into ROTATIONS), where the corner
    of its rest cells' bounding box lies (x, y in m), a yaw about the vertical through that corner (rad), and the
    height of what it rests on above the table (m: 0 on the table, the stand's height on the stand)."""

    letter: str
    rotation: int
    position: tuple[float, float]
    yaw: float = 0.0
    support: float = 0.0


@dataclass(frozen=True, slots=True)
class PickPlaceTask:
    """Move `piece` into `target` (a Placement) with `placed_cells` already built, starting at `start_q`."""

    piece: PieceOnTable
    target: object
    placed_cells: tuple[Cell, ...]
    start_q: np.ndarray
    other_pieces: tuple[PieceOnTable, ...] = ()


@dataclass(frozen=True, slots=True)
class MotionSegment:
    """One motion of the plan and what the gripper does after it ('close', 'open' or '')."""

    label: str
    kind: str  # 'joint' or 'line'
    trajectory: JointTrajectory
    gripper_after: str = ""
    finger_half_opening: float = 0.0
    holding: bool = False


@dataclass(frozen=True, slots=True)
class Transfer:
    """One pick and one place: TCP poses (4x4), the grasp width, and whether the place is the insertion."""

    pick_pose: np.ndarray
    place_pose: np.ndarray
    width: float
    insertion: bool
    tcp_in_piece: np.ndarray


@dataclass
class PickPlacePlan:
    """A complete plan the Place skill executes, or why there is none."""

    ok: bool
    reason: str = ""
    transfers: list[Transfer] = field(default_factory=list)
    segments: list[MotionSegment] = field(default_factory=list)
    regrasps: int = 0
    decisions: list[GuardDecision] = field(default_factory=list)
    planning_time: float = 0.0

    def joint_path_length(self) -> float:
        """Total joint-space path length (rad) over all segments."""
        return float(sum(s.trajectory.path_length() for s in self.segments))


# --- piece frames -------------------------------------------------------------------------------------
def _rest_offset(rotation: np.ndarray, letter: str) -> np.ndarray:
    """Cube units between the rotated reference frame and the normalised cells' frame."""
    cells = np.asarray(piece_by_name(letter).cells) @ rotation.T
    return cells.min(axis=0) + np.minimum(rotation, 0).sum(axis=1)


def piece_pose_on_table(piece: PieceOnTable, layout: CellLayout = DEFAULT_LAYOUT) -> np.ndarray:
    """World pose of the piece's reference frame (metres) for a piece lying on the table."""
    rotation = ROTATIONS[piece.rotation].astype(float)
    yaw = rot_z(piece.yaw)
    pose = np.eye(4)
    pose[:3, :3] = yaw @ rotation
    corner = np.array([piece.position[0], piece.position[1], layout.table_height + piece.support])
    pose[:3, 3] = corner - yaw @ (_rest_offset(rotation, piece.letter) * CUBE)
    return pose


def piece_pose_at_target(letter: str, rotation_index: int, anchor: Cell, layout: CellLayout = DEFAULT_LAYOUT):
    """World pose of the piece's reference frame when it fills its placement's cells with this rotation."""
    rotation = ROTATIONS[rotation_index].astype(float)
    pose = np.eye(4)
    pose[:3, :3] = rotation
    origin = np.asarray(layout.assembly_origin) + np.array([0.0, 0.0, layout.table_height])
    pose[:3, 3] = origin + (np.asarray(anchor, float) - _rest_offset(rotation, letter)) * CUBE
    return pose


def _tcp_in_piece(letter: str, rotation_index: int, tcp_cells, tool_rotation: np.ndarray) -> np.ndarray:
    """TCP pose in the piece's reference frame from a TCP given in a rest (or target-shape) cell frame."""
    rotation = ROTATIONS[rotation_index].astype(float)
    frame = np.eye(4)
    frame[:3, :3] = rotation
    frame[:3, 3] = -_rest_offset(rotation, letter) * CUBE
    tcp = np.eye(4)
    tcp[:3, :3] = tool_rotation
    tcp[:3, 3] = np.asarray(tcp_cells, float) * CUBE
    return np.linalg.inv(frame) @ tcp


def cube_centers_in(frame_from_piece: np.ndarray, letter: str) -> np.ndarray:
    """The piece's cube centres expressed in some frame, given that frame's pose of the piece frame."""
    centers = (np.asarray(piece_by_name(letter).cells, float) + 0.5) * CUBE
    return centers @ frame_from_piece[:3, :3].T + frame_from_piece[:3, 3]


def piece_cubes(pose: np.ndarray, letter: str) -> CubeSet:
    """The piece's cubes as collision obstacles for a piece-frame pose (yaw included)."""
    return CubeSet(cube_centers_in(pose, letter), pose[:3, :3].copy())


def _lifted(pose: np.ndarray, height: float = APPROACH) -> np.ndarray:
    out = pose.copy()
    out[2, 3] += height
    return out


def _class_of(rotation_index: int) -> tuple[int, int, int]:
    return tuple(int(v) for v in ROTATIONS[rotation_index].T @ np.array([0, 0, -1]))


def target_rotations(letter: str, orientation: int) -> list[int]:
    """Indices of the rotations that turn the piece into the target orientation's shape."""
    return list(_target_rotations(letter, orientation))


@cache
def _target_rotations(letter: str, orientation: int) -> tuple[int, ...]:
    cells = piece_by_name(letter).cells
    shape = orientations(cells)[orientation]
    return tuple(i for i, r in enumerate(ROTATIONS) if normalize(rotate(cells, r)) == shape)


# --- the planner ----------------------------------------------------------------------------------------
class PickPlacePlanner:
    """Plans pick-and-place tasks over the cell layout with the guard, regrasps and collision checks."""

    def __init__(self, kinematics: M0609Kinematics | None = None, layout: CellLayout = DEFAULT_LAYOUT,
                 guard: GuardConfig | None = None, regrasp_yaw: float = 0.0) -> None:
        self.kin = kinematics or M0609Kinematics()
        self.layout = layout
        self.guard = guard or GuardConfig()
        self.scene = CollisionScene(self.kin, layout)
        self.regrasp_yaw = regrasp_yaw

    # scene bookkeeping
    def _set_scene(self, task: PickPlaceTask, table: dict[str, np.ndarray], held: np.ndarray | None) -> None:
        s = self.layout.cube_size
        origin = np.asarray(self.layout.assembly_origin) + np.array([0, 0, self.layout.table_height])
        assembly = [origin + (np.asarray(c, float) + 0.5) * s for c in task.placed_cells]
        self.scene.set_cell_contents(table, assembly)
        self.scene.set_held(held)

    def _chain_clear(self, pieces: list[tuple[str, np.ndarray, str]], half: float) -> str:
        """Why a chain of consecutive motions is unsafe ('' if it is not), prefixed by the failing piece's
        name. Pieces are (name, positions, kind): 'line' (the guard on every sample), 'joint' (waypoints of a
        joint move: the guard where it ends, limits all along) or 'checked' (guarded before). Collisions are
        checked in one batch over the whole chain (one scene, one finger opening)."""
        polyline, owner = [], []
        for k, (name, positions, kind) in enumerate(pieces):
            positions = np.asarray(positions, dtype=float)
            if kind == "line":
                reasons = violations(positions, self.kin.limits, self.guard)
            elif kind == "joint":
                reasons = joint_move_violations(_joint_samples(positions), self.kin.limits, self.guard)
            else:
                reasons = []
            if reasons:
                return f"{name}: " + "; ".join(reasons)
            rows = positions if not polyline else positions[1:]  # each piece starts where the one before ends
            polyline.append(rows)
            owner += [k] * (len(rows) - (0 if len(owner) else 1))
        check = self.scene.check_joint_path(np.vstack(polyline), half)
        if check.free:
            return ""
        c = check.contacts[0]
        return f"{pieces[owner[check.at_index]][0]}: collision: {c.part} with {c.other}"

    def _split_waypoint(self, qa: np.ndarray, qb: np.ndarray) -> list[np.ndarray]:
        """Intermediate waypoints for a joint move: the Cartesian midpoint raised by SPLIT_LIFT, with the
        rotation halfway, on qa's branch."""
        pa, pb = self.kin.fk(qa), self.kin.fk(qb)
        mid = np.eye(4)
        mid[:3, 3] = (pa[:3, 3] + pb[:3, 3]) / 2 + np.array([0, 0, SPLIT_LIFT])
        mid[:3, :3] = Slerp([0, 1], Rotation.from_matrix(np.stack([pa[:3, :3], pb[:3, :3]])))(0.5).as_matrix()
        # Each leg is executed as its own joint move, so the guard holds where the first one ends too.
        return [sol.q for sol in self.kin.iter_ik(mid, reference_q=(qa + qb) / 2, branches=(solution_space(qa),))
                if not violations(sol.q[None], self.kin.limits, self.guard)]

    def _reach(self, q_from: np.ndarray, pose: np.ndarray, half: float, decisions: list | None = None,
               label: str = "", prefix: tuple[str, np.ndarray] | None = None) -> tuple | None:
        """Joint move to above `pose`, then the straight descent: (q_above, transit waypoints, descent
        trajectory). `prefix` (name, positions ending at q_from: the lift) runs before them in the same scene
        and finger opening, so one batched collision check covers the prefix, the transit and the descent."""
        above = _lifted(pose)
        failures: dict[int, list[str]] = {}
        head = [] if prefix is None else [(prefix[0], prefix[1], "checked")]
        # Nearest branch first, each polished only when the ones before it failed.
        for sol in self.kin.iter_ik(above, reference_q=q_from):
            line = straight_line(self.kin, sol.q, pose)
            if not line.ok:
                failures[sol.sol_space] = [line.reason]
                continue
            # What is checked is what is executed: the time-scaled spline through the line's waypoints.
            descent = time_parameterize(line.joints, self.kin.limits, LINE_SPEED_SCALE)
            tail = [("descent", descent.positions, "line")]
            transit = np.array([q_from, sol.q])
            why = self._chain_clear(head + [("transit", transit, "joint")] + tail, half)
            split_note = ""
            if why.startswith("transit"):
                for q_mid in self._split_waypoint(q_from, sol.q):
                    candidate = np.array([q_from, q_mid, sol.q])
                    why_split = self._chain_clear(head + [("transit", candidate, "joint")] + tail, half)
                    if not why_split:
                        transit, split_note = candidate, f"split through an intermediate waypoint ({why})"
                        why = ""
                        break
                    if not why_split.startswith("transit"):
                        why = why_split
                        break
            if prefix is not None and why.startswith(prefix[0]):
                if decisions is not None:
                    decisions.append(GuardDecision(GuardAction.REGRASP, f"{label.replace(' place', '')} {why}"))
                return None
            if why:
                failures[sol.sol_space] = [why]
                continue
            if decisions is not None:
                if failures:
                    first = next(iter(failures))
                    decisions.append(GuardDecision(GuardAction.OTHER_BRANCH, f"{label}: solution space {first}: "
                                                   f"{failures[first][0]}; solution space {sol.sol_space} is clear"))
                if split_note:
                    decisions.append(GuardDecision(GuardAction.INTERMEDIATE_WAYPOINT, f"{label}: {split_note}"))
            return sol.q, transit, descent
        if decisions is not None:
            detail = "; ".join(f"sol {b}: {r[0]}" for b, r in failures.items()) or "no IK solution"
            decisions.append(GuardDecision(GuardAction.REGRASP, f"{label}: every branch fails ({detail})"))
        return None

    def _plan_transfer(self, task, q0, table, letter, pick, place, tcp_in_piece, width, piece_id, insertion,
                       decisions, label):
        """Segments of one transfer, or None. `table` maps piece ids to cube centres (the piece included)."""
        half_open, half_closed = width / 2 + RELEASE_GAP, width / 2
        held = cube_centers_in(np.linalg.inv(tcp_in_piece), letter)
        key = (q0.tobytes(), pick.tobytes(), width)
        if key not in self._pick_cache:  # several places are tried for one pick: plan the pick once
            self._set_scene(task, table, None)
            self._pick_cache[key] = self._reach(q0, pick, half_open, decisions, f"{label} pick")
        reached = self._pick_cache[key]
        if reached is None:
            return None
        q_above_pick, transit_a, descent_a = reached
        rest = {k: v for k, v in table.items() if k != piece_id}
        self._set_scene(task, rest, held)
        lift = _reversed(descent_a)  # the descent's guard holds for it; its collisions are checked with the place
        reached = self._reach(q_above_pick, place, half_closed, decisions, f"{label} place", ("lift", lift.positions))
        if reached is None:
            return None
        q_above_place, transit_b, descent_b = reached
        released = place @ np.linalg.inv(tcp_in_piece)
        self._set_scene(task, dict(rest, placed=piece_cubes(released, letter)), None)
        retreat = _reversed(descent_b)
        why = self._chain_clear([("retreat", retreat.positions, "checked")], half_open)
        if why:
            decisions.append(GuardDecision(GuardAction.REGRASP, f"{label} {why}"))
            return None
        lim = self.kin.limits
        lines = {"descend to pick": descent_a, "lift": lift, "descend to place": descent_b, "retreat": retreat}

        def legs(waypoints: np.ndarray, text: str, half: float, holding: bool) -> list[MotionSegment]:
            return [MotionSegment(f"{label}: {text}" + (f" ({k + 1}/{len(waypoints) - 1})" if len(waypoints) > 2 else ""),
                                  "joint", time_parameterize(waypoints[k:k + 2], lim), "", half, holding)
                    for k in range(len(waypoints) - 1)]

        segments = [
            *legs(transit_a, "to above pick", half_open, False),
            MotionSegment(f"{label}: descend to pick", "line", lines["descend to pick"], "close", half_open),
            MotionSegment(f"{label}: lift", "line", lines["lift"], "", half_closed, True),
            *legs(transit_b, "to above place", half_closed, True),
            MotionSegment(f"{label}: descend to place", "line", lines["descend to place"], "open", half_closed, True),
            MotionSegment(f"{label}: retreat", "line", lines["retreat"], "", half_open),
        ]
        return segments, retreat.positions[-1], Transfer(pick, place, width, insertion, tcp_in_piece)

    def plan(self, task: PickPlaceTask, max_regrasps: int = 2) -> PickPlacePlan:
        """The guarded plan with the fewest regrasps that the arm can execute, or the reasons there is none."""
        started = time.perf_counter()
        self._pick_cache: dict = {}
        letter = task.piece.letter
        target = task.target
        decisions: list[GuardDecision] = []
        goals = target_classes(letter, target.orientation)
        final_grasps = insertion_grasps(letter, target.orientation, tuple(target.anchor), task.placed_cells,
                                        self.layout)
        sequences = regrasp_sequences(letter, _class_of(task.piece.rotation), goals, max_regrasps)
        if not final_grasps or not sequences:
            why = "no grasp can insert it without touching placed cubes" if not final_grasps else \
                "no tilted places on the stand reach a rest its target orientation can be inserted from"
            return PickPlacePlan(False, why, planning_time=time.perf_counter() - started)
        table0 = {f"other{i}": piece_cubes(piece_pose_on_table(p, self.layout), p.letter)
                  for i, p in enumerate(task.other_pieces)}
        for sequence in sequences:
            if len(sequence) > 1:
                decisions.append(GuardDecision(GuardAction.REGRASP,
                                               f"target class {sequence[-1]} needs {len(sequence) - 1} regrasp(s)"))
            result = self._plan_sequence(task, sequence, final_grasps, table0, decisions)
            if result is not None:
                segments, transfers = result
                return PickPlacePlan(True, "", transfers, segments, len(sequence) - 1, decisions,
                                     time.perf_counter() - started)
        last = decisions[-1].reason if decisions else "no sequence"
        return PickPlacePlan(False, f"no executable plan ({last})", decisions=decisions,
                             planning_time=time.perf_counter() - started)

    def _plan_sequence(self, task, sequence, final_grasps, table0, decisions):
        """Execute one class sequence: greedy tilted places on the regrasp area (the first executable one per
        step, no backtracking), then the insertion; None when a step cannot be executed."""
        letter = task.piece.letter
        piece = task.piece
        q = np.asarray(task.start_q, float)
        segments: list[MotionSegment] = []
        transfers: list[Transfer] = []
        for step, next_class in enumerate(sequence[1:], start=1):
            placed = False
            attempts = 0
            piece_pose = piece_pose_on_table(piece, self.layout)
            for tilt in tilted_places(letter, piece.rotation):
                if _class_of(tilt.new_rotation) != next_class:
                    continue
                tcp_in_piece = _tcp_in_piece(letter, piece.rotation, tilt.grasp.tcp, tilt.grasp.tool_rotation())
                pick = piece_pose @ tcp_in_piece
                table = dict(table0, piece=piece_cubes(piece_pose, letter))
                for yaw in STAND_YAWS:
                    attempts += 1
                    if attempts > MAX_REGRASP_ATTEMPTS:
                        return None
                    new_piece = self._on_stand(letter, tilt, tcp_in_piece, yaw)
                    place = piece_pose_on_table(new_piece, self.layout) @ tcp_in_piece
                    place[2, 3] += tilt.drop
                    result = self._plan_transfer(task, q, table, letter, pick, place, tcp_in_piece,
                                                 tilt.grasp.width, "piece", False, decisions, f"regrasp {step}")
                    if result is None:
                        continue
                    segs, q, transfer = result
                    segments += segs
                    transfers.append(transfer)
                    piece = new_piece
                    placed = True
                    break
                if placed:
                    break
            if not placed:
                return None
        # The insertion: the final rest's grasps that insert cleanly, mapped through the target rotation.
        piece_pose = piece_pose_on_table(piece, self.layout)
        table = dict(table0, piece=piece_cubes(piece_pose, letter))
        for rotation_index in target_rotations(letter, task.target.orientation):
            if _class_of(rotation_index) != sequence[-1]:
                continue
            target_pose = piece_pose_at_target(letter, rotation_index, task.target.anchor, self.layout)
            # The insertion grasps are defined on the orientation's shape, whose frame is this rotation's.
            for grasp in _by_preference(final_grasps):
                tcp_in_piece = _tcp_in_piece(letter, rotation_index, grasp.tcp, grasp.tool_rotation())
                pick = piece_pose @ tcp_in_piece
                if pick[2, 2] > -0.999:
                    continue
                place = target_pose @ tcp_in_piece
                result = self._plan_transfer(task, q, table, letter, pick, place, tcp_in_piece, grasp.width,
                                             "piece", True, decisions, "insert")
                if result is None:
                    continue
                segs, q, transfer = result
                return segments + segs, transfers + [transfer]
        return None

    def _on_stand(self, letter: str, tilt, tcp_in_piece: np.ndarray, yaw: float) -> PieceOnTable:
        """The piece as a tilted place leaves it on the stand, turned by `yaw` (a multiple of 90 deg, so the
        square stand looks the same to the gripper): the TCP where the set-down put it."""
        stand = self.layout.regrasp_stand
        probe = PieceOnTable(letter, tilt.new_rotation, (0.0, 0.0), yaw, stand.height)
        tcp = piece_pose_on_table(probe, self.layout) @ tcp_in_piece
        want = np.array(stand.center) + (rot_z(yaw) @ tilt.stand_tcp)[:2]
        corner = want - tcp[:2, 3]
        return PieceOnTable(letter, tilt.new_rotation, (float(corner[0]), float(corner[1])), yaw, stand.height)


def _joint_samples(waypoints: np.ndarray) -> np.ndarray:
    """A joint move through its waypoints sampled at <= 1 deg (for the guard's limit checks)."""
    parts = [waypoints[:1]]
    for qa, qb in zip(waypoints[:-1], waypoints[1:], strict=True):
        n = max(2, int(math.ceil(np.max(np.abs(qb - qa)) / math.radians(1.0))) + 1)
        parts.append(np.linspace(qa, qb, n)[1:])
    return np.vstack(parts)


def _reversed(traj: JointTrajectory) -> JointTrajectory:
    """The same path run backwards with the same (symmetric) timing: lift after a descent, retreat."""
    return JointTrajectory(traj.times, traj.positions[::-1].copy(), -traj.velocities[::-1], traj.accelerations[::-1].copy(),
                           traj.duration, traj.peak_jerk, traj.velocity_ratio, traj.acceleration_ratio)


def _by_preference(grasps: tuple[Grasp, ...]) -> list[Grasp]:
    """Narrow grasps low on the piece first: they hold best and leave the most room beside the fingers."""
    return sorted(grasps, key=lambda g: (g.tcp[2], g.width))


# --- the baseline -----------------------------------------------------------------------------------------
def plan_naive(task: PickPlaceTask, kin: M0609Kinematics, layout: CellLayout = DEFAULT_LAYOUT) -> PickPlacePlan:
    """Baseline: the nearest IK solution of each pose, first grasp, no guard, no collision checks, no regrasp.
    `kin` should carry the hardware limits only (zero software margins)."""
    started = time.perf_counter()
    letter, target = task.piece.letter, task.target
    if _class_of(task.piece.rotation) not in target_classes(letter, target.orientation):
        return PickPlacePlan(False, "target orientation needs a regrasp", planning_time=time.perf_counter() - started)
    rotation_index = next(r for r in target_rotations(letter, target.orientation)
                          if _class_of(r) == _class_of(task.piece.rotation))
    shape = orientations(piece_by_name(letter).cells)[target.orientation]
    grasps = top_down_grasps(shape)
    if not grasps:
        return PickPlacePlan(False, "no grasp", planning_time=time.perf_counter() - started)
    grasp = grasps[0]
    tcp_in_piece = _tcp_in_piece(letter, rotation_index, grasp.tcp, grasp.tool_rotation())
    pick = piece_pose_on_table(task.piece, layout) @ tcp_in_piece
    place = piece_pose_at_target(letter, rotation_index, target.anchor, layout) @ tcp_in_piece
    q = np.asarray(task.start_q, float)
    segments: list[MotionSegment] = []
    half_open, half_closed = grasp.width / 2 + RELEASE_GAP, grasp.width / 2
    for label, pose, half, holding in (("pick", pick, half_open, False), ("place", place, half_closed, True)):
        solutions = kin.ik(_lifted(pose), reference_q=q)
        if not solutions:
            return PickPlacePlan(False, f"no IK above {label}", planning_time=time.perf_counter() - started)
        q_above = min(solutions, key=lambda s: float(np.sum(np.abs(s.q - q)))).q  # nearest: one solution
        line = straight_line(kin, q_above, pose)
        if not line.ok:
            return PickPlacePlan(False, f"{label} descent: {line.reason}", planning_time=time.perf_counter() - started)
        segments.append(MotionSegment(f"to above {label}", "joint", time_parameterize([q, q_above], kin.limits), "",
                                      half_closed if holding else half_open, holding))
        segments.append(MotionSegment(f"descend to {label}", "line", time_parameterize(line.joints, kin.limits, 0.3),
                                      "open" if holding else "close", half, holding))
        back = line.joints[::-1]
        segments.append(MotionSegment(f"up from {label}", "line", time_parameterize(back, kin.limits, 0.3), "",
                                      half_open if holding else half_closed, not holding))
        q = back[-1]
    transfer = Transfer(pick, place, grasp.width, True, tcp_in_piece)
    return PickPlacePlan(True, "", [transfer], segments, 0, [], time.perf_counter() - started)
