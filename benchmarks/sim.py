"""Simulation benchmark: physics speed, RGB-D frame time, and a scripted ground-truth pick-and-place.

The pick-and-place here is a test harness, not a skill: it reads `SimBackend.ground_truth()` to find the
pieces, plans a top-down grasp on the cube grid, and drives the arm through the driver interfaces.
Run: `.venv/bin/python benchmarks/sim.py [--runs 100] [--slip-runs 100]`.
Physics speed in the summary line is simulated seconds per CPU second of this process (what the simulation
costs on one core); the wall-clock figure is printed too and only matches it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from drivers.interfaces import DriverError, JointTrajectory, MotionStatus  # noqa: E402
from drivers.sim import SimBackend, make_sim  # noqa: E402
from drivers.sim.m0609_model import VELOCITY_LIMITS  # noqa: E402
from skills.nodes.geometry import top_down_pose  # noqa: E402  (the skills' own top-down TCP pose)
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name  # noqa: E402
from world_model.robot.tooling import RG2  # noqa: E402

TICK = 0.01  # s per runner tick
TRAVEL_HEIGHT = 0.16  # m of TCP above the table for every sideways move: the fingertips clear a 75 mm piece
LINE_SPEED = 0.15  # m/s for the vertical moves
JOINT_SPEED_FRACTION = 0.5
FINGER_CLEARANCE = 0.010  # m each side when opening before a grasp
GRIP_FORCE = 15.0  # N, the law's target
PLACE_CLEARANCE = 0.002  # m above the table when releasing
POSITION_TOLERANCE = 0.005  # m, placed piece vs target
ANGLE_TOLERANCE = np.deg2rad(5.0)
HOME_BRANCH = 2  # Doosan solution space of the home pose
HOUSING_BELOW_TCP = RG2.flange_to_tcp - RG2.body_size[2]  # m from the TCP up to the housing's underside


@dataclass(frozen=True)
class TopGrasp:
    """A top-down grasp: TCP pose (closing along its x axis, z down) and the width of the grasped run (m)."""

    tcp: np.ndarray
    width: float


def _grid_frame(pose: np.ndarray) -> tuple[float, np.ndarray]:
    """Yaw of a resting piece's grid and its cells' integer map (signed permutation) in that yawed frame."""
    rot = pose[:3, :3]
    vertical = int(np.argmax(np.abs(rot[2])))
    horizontal = rot[:, (vertical + 1) % 3]
    yaw = float(np.arctan2(horizontal[1], horizontal[0]))
    local = Rotation.from_euler("z", -yaw).as_matrix() @ rot
    return yaw, np.round(local).astype(int)


def grasp_candidates(letter: str, pose: np.ndarray, cube_size: float) -> list[TopGrasp]:
    """Top-down grasps across one straight run of cubes that clear the fingers and the housing, best first
    (closest to the centre of mass: least torque in the grip)."""
    yaw, grid = _grid_frame(pose)
    cells = np.array(piece_by_name(letter).cells) @ grid.T
    occupied = {tuple(c) for c in cells}
    zmin, zmax = cells[:, 2].min(), cells[:, 2].max()
    com = cells.mean(axis=0)
    scored: dict[tuple, tuple[float, TopGrasp]] = {}
    for axis in (0, 1):
        step = np.eye(3, dtype=int)[axis]
        for c in cells:
            lo, hi = c.copy(), c.copy()
            while tuple(lo - step) in occupied:
                lo -= step
            while tuple(hi + step) in occupied:
                hi += step
            layer = c[2] - zmin
            # Fingers beside the run must find free cells at this layer and every layer above it.
            blocked = any(tuple(end + k * np.array([0, 0, 1])) in occupied
                          for end in (lo - step, hi + step) for k in range(0, zmax - c[2] + 1))
            housing_clear = (zmax - zmin + 1) * cube_size < (layer + 0.5) * cube_size + HOUSING_BELOW_TCP - 0.005
            key = (axis, *lo, *hi)
            if blocked or not housing_clear or key in scored:
                continue
            centre = (lo + hi) / 2.0
            world = pose[:3, 3] + Rotation.from_euler("z", yaw).as_matrix() @ (centre * cube_size)
            closing_yaw = yaw + (np.pi / 2 if axis == 1 else 0.0)
            grasp = TopGrasp(top_down_pose(world, closing_yaw), float((hi - lo)[axis] + 1) * cube_size)
            scored[key] = (float(np.linalg.norm((centre - com)[:2])) - 0.01 * layer, grasp)
    return [g for _, g in sorted(scored.values(), key=lambda item: item[0])]


def _rectangles_overlap(c1, axes1, half1, c2, axes2, half2) -> bool:
    """Separating-axis test of two rectangles in the plane (centres, unit axes as rows, half sizes)."""
    d = np.asarray(c2) - np.asarray(c1)
    for axis in (*axes1, *axes2):
        r1 = sum(h * abs(float(a @ axis)) for h, a in zip(half1, axes1, strict=True))
        r2 = sum(h * abs(float(a @ axis)) for h, a in zip(half2, axes2, strict=True))
        if abs(float(d @ axis)) > r1 + r2:
            return False
    return True


def fingers_clear(grasp: TopGrasp, others: list[tuple[np.ndarray, float, np.ndarray, float]],
                  margin: float = 0.003) -> bool:
    """Whether the opened fingers, and the housing above them, come down clear of the other pieces' cubes
    (xy centre, half size, grid axes, top height)."""
    x = grasp.tcp[:2, 0] / np.linalg.norm(grasp.tcp[:2, 0])
    y = np.array([-x[1], x[0]])
    thickness, finger_width, _ = RG2.finger_size
    parts = [(grasp.tcp[:2, 3] + side * (grasp.width / 2 + FINGER_CLEARANCE + thickness / 2) * x,
              (thickness / 2 + margin, finger_width / 2 + margin), -np.inf) for side in (-1.0, 1.0)]
    # The housing only meets cubes that reach up to its underside.
    parts.append((grasp.tcp[:2, 3], (RG2.body_size[0] / 2 + margin, RG2.body_size[1] / 2 + margin),
                  grasp.tcp[2, 3] + HOUSING_BELOW_TCP - margin))
    for centre, half, bottom in parts:
        for cube_centre, cube_half, cube_axes, top in others:
            if top > bottom and _rectangles_overlap(centre, (x, y), half, cube_centre, cube_axes,
                                                    (cube_half, cube_half)):
                return False
    return True


def plan_top_grasp(letter: str, pose: np.ndarray, cube_size: float,
                   others: list[tuple[np.ndarray, float, np.ndarray, float]] = ()) -> TopGrasp:
    """The best grasp whose fingers clear the `others` (cubes of the other pieces); the best one if none does."""
    candidates = grasp_candidates(letter, pose, cube_size)
    if not candidates:
        raise RuntimeError(f"no top-down grasp for piece {letter} in this pose")
    return next((g for g in candidates if fingers_clear(g, others)), candidates[0])


def other_cubes(gt, letter: str) -> list[tuple[np.ndarray, float, np.ndarray, float]]:
    """Every cube of every other piece: xy centre, half size, grid axes in the table plane, top height."""
    out = []
    for other, pose in gt.piece_poses.items():
        if other == letter:
            continue
        s = gt.domain.pieces[other].cube_size
        yaw, _ = _grid_frame(pose)
        axes = (np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)]))
        out += [(c[:2], s / 2, axes, c[2] + s / 2) for c in _cubes(other, pose, s)]
    return out


def joint_move(q0: np.ndarray, q1: np.ndarray, fraction: float = JOINT_SPEED_FRACTION, n: int = 40) -> JointTrajectory:
    """A smooth (cosine-profile) joint move whose peak speed is `fraction` of each joint's limit."""
    delta = np.abs(q1 - q0)
    duration = max(float(np.max(delta / (fraction * VELOCITY_LIMITS))) * np.pi / 2, 0.2)
    tau = np.linspace(0.0, 1.0, n)
    s = (1.0 - np.cos(np.pi * tau)) / 2.0
    return JointTrajectory(tau * duration, q0 + s[:, None] * (q1 - q0))


class Harness:
    """Drives one SimBackend through the driver interfaces with ground-truth targets."""

    def __init__(self, backend: SimBackend, arm=None, gripper=None) -> None:
        from world_model.robot.kinematics import M0609Kinematics

        self.sim = backend
        self.travel_z = backend.ground_truth().table_z + TRAVEL_HEIGHT
        self.arm = arm or backend.arm
        self.gripper = gripper or backend.gripper
        self.kin = M0609Kinematics()

    def wait(self, done, timeout: float) -> bool:
        """Tick the backend until `done()` or `timeout` seconds of sim time."""
        end = self.sim.clock.now() + timeout
        while self.sim.clock.now() < end:
            self.sim.step(TICK)
            if done():
                return True
        return False

    def wait_arm(self, timeout: float = 8.0) -> bool:
        """Wait for the arm's motion to finish; True when it reached its goal."""
        self.wait(lambda: self.arm.status() != MotionStatus.MOVING, timeout)
        return self.arm.status() == MotionStatus.DONE

    def wait_gripper(self, timeout: float = 2.0) -> None:
        """Wait for the fingers to stop."""
        self.wait(lambda: self.gripper.status() != MotionStatus.MOVING, timeout)

    def joint_goal(self, tcp: np.ndarray, allow_flip: bool = True) -> np.ndarray:
        """The IK solution nearest the current joints; with `allow_flip` also for the tool turned by 180 deg
        about its axis (the same grasp for an empty gripper, not for a held piece)."""
        q_now = self.arm.joint_positions()
        best = None
        for flip in (0.0, np.pi) if allow_flip else (0.0,):
            target = tcp @ np.diag([np.cos(flip), np.cos(flip), 1.0, 1.0]) if flip else tcp
            # Prefer the home branch (shoulder in front, elbow up, wrist not flipped): far from singularities.
            solutions = self.kin.ik(target, reference_q=q_now, branches=(HOME_BRANCH,)) or self.kin.ik(
                target, reference_q=q_now)
            for sol in solutions:
                cost = float(np.max(np.abs(sol.q - q_now) / VELOCITY_LIMITS))
                if best is None or cost < best[0]:
                    best = (cost, sol.q)
        if best is None:
            raise RuntimeError(f"no IK for TCP at {np.round(tcp[:3, 3], 3).tolist()}")
        return best[1]

    def move_to(self, tcp: np.ndarray, allow_flip: bool = True) -> bool:
        """Joint move to a TCP pose."""
        q_goal = self.joint_goal(tcp, allow_flip)
        self.arm.move_joint(joint_move(self.arm.joint_positions(), q_goal))
        return self.wait_arm()

    def line_to(self, tcp: np.ndarray) -> bool:
        """Straight-line TCP move, keeping the current tool orientation's IK branch."""
        self.arm.move_line([tcp], LINE_SPEED)
        return self.wait_arm()

    def at_travel_height(self, pose: np.ndarray) -> np.ndarray:
        """The same pose lifted to the travel height."""
        lifted = pose.copy()
        lifted[2, 3] = self.travel_z
        return lifted

    def pick(self, letter: str, grasp: TopGrasp | None = None) -> tuple[bool, np.ndarray]:
        """Grasp a piece (with `grasp`, else the best one planned now) and lift it to the travel height; returns
        (holding, pose of the piece in the TCP frame)."""
        gt = self.sim.ground_truth()
        s = gt.domain.pieces[letter].cube_size
        if grasp is None:
            grasp = plan_top_grasp(letter, gt.piece_poses[letter], s, other_cubes(gt, letter))
        self.gripper.open(min(grasp.width + 2 * FINGER_CLEARANCE, RG2.stroke_max))
        if not self.move_to(self.at_travel_height(grasp.tcp)):
            return False, np.eye(4)
        self.wait_gripper()
        down = self.arm.tcp_pose()
        down[2, 3] = grasp.tcp[2, 3]
        if not self.line_to(down):
            return False, np.eye(4)
        self.gripper.grip(max(grasp.width - 0.015, 0.0), GRIP_FORCE)
        self.wait_gripper()
        self.wait(lambda: False, 0.15)  # let the force law settle before lifting
        self.line_to(self.at_travel_height(down))
        self.wait(lambda: False, 0.1)
        # Where the piece ended up in the hand (it may pivot a little as it leaves the table).
        gt = self.sim.ground_truth()
        in_tool = np.linalg.inv(gt.tcp_pose) @ gt.piece_poses[letter]
        return self.gripper.object_detected(), in_tool

    def place(self, letter: str, target: np.ndarray, in_tool: np.ndarray) -> bool:
        """Carry the held piece over `target` (a resting piece pose), lower it, release, lift back up."""
        tcp_place = target @ np.linalg.inv(in_tool)
        tcp_place[2, 3] += PLACE_CLEARANCE
        ok = self.move_to(self.at_travel_height(tcp_place), allow_flip=False) and self.line_to(tcp_place)
        self.gripper.open(min(self.gripper.width() + 2 * FINGER_CLEARANCE, RG2.stroke_max))
        self.wait_gripper()
        self.line_to(self.at_travel_height(self.arm.tcp_pose()))
        return ok

    def placed_within_tolerance(self, letter: str, target: np.ndarray) -> bool:
        """Whether the piece rests at its target pose."""
        self.wait(lambda: self.sim.ground_truth().piece_speeds[letter] < 0.005, 1.0)
        pose = self.sim.ground_truth().piece_poses[letter]
        dist = float(np.linalg.norm(pose[:3, 3] - target[:3, 3]))
        angle = float(Rotation.from_matrix(pose[:3, :3].T @ target[:3, :3]).magnitude())
        return dist < POSITION_TOLERANCE and angle < ANGLE_TOLERANCE


# Targets: the staging layout mirrored to the other side of the table (y - 0.62 m). The regrasp stand stands in
# the middle of that region, so every target is checked against the static obstacles with the gripper as it
# will arrive there (the planned grasp carried over), and moved a little when it is not clear.
TARGET_SHIFT = (0.0, -0.62)
# Per piece, if its target is not clear: extra shifts (m) tried in order, each with a few random turns.
FALLBACK_SHIFTS = tuple(sorted(((dx, dy) for dy in (0.0, -0.03, 0.03, -0.06, 0.06, 0.09, 0.12, 0.15)
                               for dx in (0.0, -0.03, 0.03, -0.06, 0.06, -0.09, 0.09, -0.12, 0.12)),
                              key=lambda d: (abs(d[0]) + abs(d[1]), d)))
REACH = 0.58  # m from the base axis: top-down places farther out have no IK at the travel height
OBSTACLE_MARGIN = 0.02  # m between the gripper (housing, open fingers) or a cube and an obstacle: a held piece
# pivots a few mm in the hand, and the joint moves at travel height sway


@dataclass(frozen=True)
class Obstacle:
    """A static box on the table the harness keeps the gripper and the pieces away from (axis-aligned)."""

    centre: np.ndarray  # xy
    half: np.ndarray  # xy half sizes
    top: float  # z of its top face


def static_obstacles(backend: SimBackend) -> list[Obstacle]:
    """The collidable static boxes of the scene (regrasp stand, fixture walls), read from the model."""
    m, d = backend.world.model, backend.world.data
    found = []
    for g in range(m.ngeom):
        collidable = m.geom_contype[g] or m.geom_conaffinity[g]  # the stand's box meets only the pads
        if m.geom_bodyid[g] == 0 and m.geom_type[g] == 6 and collidable:  # 6: mjGEOM_BOX
            found.append(Obstacle(d.geom_xpos[g][:2].copy(), m.geom_size[g][:2].copy(),
                                  float(d.geom_xpos[g][2] + m.geom_size[g][2])))
    return found


def target_pose(start: np.ndarray, yaw: float, cube_size: float, letter: str,
                shift: tuple[float, float] = TARGET_SHIFT) -> np.ndarray:
    """Where a piece goes: its staging pose moved by `shift` (m in x, y) and turned by `yaw` about its cube
    centroid."""
    cells = np.array(piece_by_name(letter).cells, dtype=float) * cube_size
    centroid = start[:3, :3] @ cells.mean(axis=0) + start[:3, 3]
    turn = np.eye(4)
    turn[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    to_centroid = np.eye(4)
    to_centroid[:3, 3] = centroid
    moved = np.eye(4)
    moved[:2, 3] = shift
    return moved @ to_centroid @ turn @ np.linalg.inv(to_centroid) @ start


def _cubes(letter: str, pose: np.ndarray, cube_size: float) -> np.ndarray:
    cells = np.array(piece_by_name(letter).cells, dtype=float) * cube_size
    return cells @ pose[:3, :3].T + pose[:3, 3]


def gripper_parts(tcp: np.ndarray, width: float) -> list[tuple[np.ndarray, tuple[np.ndarray, np.ndarray], tuple, float]]:
    """Footprints of the open fingers and the housing at a TCP pose: (xy centre, unit axes, half sizes, bottom z)."""
    x = tcp[:2, 0] / np.linalg.norm(tcp[:2, 0])
    y = np.array([-x[1], x[0]])
    thickness, finger_width, _ = RG2.finger_size
    parts = [(tcp[:2, 3] + side * (width / 2 + FINGER_CLEARANCE + thickness / 2) * x, (x, y),
              (thickness / 2, finger_width / 2), -np.inf) for side in (-1.0, 1.0)]
    parts.append((tcp[:2, 3], (x, y), (RG2.body_size[0] / 2, RG2.body_size[1] / 2), tcp[2, 3] + HOUSING_BELOW_TCP))
    return parts


def place_is_clear(letter: str, target: np.ndarray, cube_size: float, grasp: TopGrasp | None, start: np.ndarray,
                   obstacles: list[Obstacle]) -> bool:
    """Whether the piece at `target`, and the gripper placing it with `grasp` (planned at `start`), keep
    OBSTACLE_MARGIN from every obstacle."""
    axes = (np.array([1.0, 0.0]), np.array([0.0, 1.0]))
    m = OBSTACLE_MARGIN
    parts = [(c[:2], axes, (cube_size / 2, cube_size / 2), -np.inf) for c in _cubes(letter, target, cube_size)]
    if grasp is not None:
        tcp = target @ np.linalg.inv(start) @ grasp.tcp
        tcp[2, 3] += PLACE_CLEARANCE
        parts += gripper_parts(tcp, grasp.width)
    for ob in obstacles:
        for centre, part_axes, half, bottom in parts:
            if ob.top > bottom and _rectangles_overlap(centre, part_axes, (half[0] + m, half[1] + m),
                                                       ob.centre, axes, tuple(ob.half)):
                return False
    return True


def _fingers_clear_of_placed(target: np.ndarray, grasp: TopGrasp | None, start: np.ndarray,
                             placed: dict[str, np.ndarray], gt) -> bool:
    """Whether the open fingers releasing a piece at `target` clear the pieces already at their targets."""
    if grasp is None or not placed:
        return True
    tcp = target @ np.linalg.inv(start) @ grasp.tcp
    others = []
    for k, pose in placed.items():
        s = gt.domain.pieces[k].cube_size
        yaw, _ = _grid_frame(pose)
        axes = (np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)]))
        others += [(c[:2], s / 2, axes, c[2] + s / 2) for c in _cubes(k, pose, s)]
    return fingers_clear(TopGrasp(tcp, grasp.width), others)


def episode_targets(gt, rng: np.random.Generator, max_turn: float = np.deg2rad(20.0),
                    obstacles: list[Obstacle] = (), grasps: dict[str, TopGrasp] | None = None) -> dict[str, np.ndarray]:
    """A target pose per piece, turned by a random yaw: clear of the other targets, within reach and, with the
    gripper as `grasps` will bring it, its fingers clear of the pieces placed before it and everything clear of
    the `obstacles`; a piece whose place is not clear is moved (FALLBACK_SHIFTS, nearest first)."""
    targets: dict[str, np.ndarray] = {}
    for letter in PIECE_LETTERS:
        s = gt.domain.pieces[letter].cube_size
        start = gt.piece_poses[letter]
        grasp = (grasps or {}).get(letter)
        chosen = None
        for k, (dx, dy) in enumerate(FALLBACK_SHIFTS):
            shift = (TARGET_SHIFT[0] + dx, TARGET_SHIFT[1] + dy)
            for attempt in range(20 if k == 0 else 6):
                yaw = float(rng.uniform(-max_turn, max_turn)) if attempt < 19 else 0.0
                pose = target_pose(start, yaw, s, letter, shift)
                cubes = _cubes(letter, pose, s)
                clear = all(np.min(np.linalg.norm(cubes[:, None, :2] - _cubes(j, t, s)[None, :, :2], axis=2))
                            > s * np.sqrt(2) + 0.006 for j, t in targets.items())
                clear = clear and float(np.max(np.linalg.norm(cubes[:, :2], axis=1))) < REACH
                if (clear and place_is_clear(letter, pose, s, grasp, start, list(obstacles))
                        and _fingers_clear_of_placed(pose, grasp, start, targets, gt)):
                    chosen = pose
                    break
            if chosen is not None:
                break
        targets[letter] = chosen if chosen is not None else target_pose(start, 0.0, s, letter)
    return targets


def episode_grasps(gt) -> dict[str, TopGrasp]:
    """The grasp each piece will be picked with, planned on the episode's initial layout (pieces without a
    top-down grasp are left out: their pick fails)."""
    grasps = {}
    for k in PIECE_LETTERS:
        try:
            grasps[k] = plan_top_grasp(k, gt.piece_poses[k], gt.domain.pieces[k].cube_size, other_cubes(gt, k))
        except RuntimeError:
            continue
    return grasps


def pick_place_episode(seed: int) -> tuple[int, int, Counter]:
    """Move every piece of a randomised episode to its target.

    Returns (pieces placed within tolerance, 7, why the others failed)."""
    sim = make_sim(seed)
    harness = Harness(sim)
    gt = sim.ground_truth()
    grasps = episode_grasps(gt)
    targets = episode_targets(gt, np.random.default_rng([seed, 7]), obstacles=static_obstacles(sim), grasps=grasps)
    placed = 0
    failures: Counter = Counter()
    for letter in PIECE_LETTERS:
        target = targets[letter]
        try:
            holding, in_tool = harness.pick(letter, grasps.get(letter))
            if not holding:
                failures["not held after the grip"] += 1
                harness.gripper.open()
                continue
            harness.place(letter, target, in_tool)
        except (RuntimeError, DriverError) as err:  # no grasp / no IK / refused motion: a failed placement
            failures[str(err).split(" at ")[0].split(":")[0]] += 1
            harness.gripper.open()
            continue
        if harness.placed_within_tolerance(letter, target):
            placed += 1
        else:
            failures["placed outside 5 mm / 5 deg"] += 1
    sim.close()
    return placed, len(PIECE_LETTERS), failures


def slip_episode(seed: int) -> bool:
    """Pick one piece with a grasp slip injected 0.3 s into the transport; True when the piece was dropped
    (it ends out of the gripper, resting on the table, and the gripper no longer senses it)."""
    from drivers.faults import FaultPlan, inject

    sim = make_sim(seed)
    plan = FaultPlan.from_config([{"when": {"event": "transport", "delay": 0.3}, "fault": "grasp_slip"}])
    faulty = inject(sim, plan, seed=seed)
    harness = Harness(sim, arm=faulty.arm, gripper=faulty.gripper)
    letter = PIECE_LETTERS[seed % len(PIECE_LETTERS)]
    target = episode_targets(sim.ground_truth(), np.random.default_rng([seed, 7]),
                             obstacles=static_obstacles(sim))[letter]
    harness.pick(letter)
    harness.move_to(top_down_pose(harness.at_travel_height(target)[:3, 3], 0.0))
    harness.wait(lambda: sim.ground_truth().piece_speeds[letter] < 0.005, 1.0)
    gt = sim.ground_truth()
    on_table = gt.piece_poses[letter][2, 3] < gt.table_z + 3 * gt.domain.pieces[letter].cube_size
    dropped = letter not in gt.held_pieces and on_table and not faulty.gripper.object_detected()
    sim.close()
    return bool(dropped and len(faulty.injector.fired) == 1)


def physics_speed(seconds: float = 4.0) -> tuple[float, float]:
    """Sim seconds per wall second and per CPU second of this process, with all pieces present and the arm
    sweeping back and forth through joint moves (controllers and the runner-style 10 ms ticks included)."""
    sim = make_sim(0)
    q0 = sim.arm.joint_positions()
    q1 = q0 + np.array([0.8, 0.3, -0.3, 0.5, 0.4, 1.0])
    wall, cpu = time.perf_counter(), time.process_time()
    while sim.clock.now() < seconds:
        if sim.arm.status() != MotionStatus.MOVING:
            q = sim.arm.joint_positions()
            sim.arm.move_joint(joint_move(q, q1 if np.allclose(q, q0, atol=0.05) else q0))
        sim.step(TICK)
    return seconds / (time.perf_counter() - wall), seconds / (time.process_time() - cpu)


@dataclass(frozen=True)
class StepProfile:
    """Where one physics step's time goes in the physics_speed scenario (wall us per step)."""

    mj_step: float  # inside mujoco.mj_step
    python: float  # the drivers' controllers and the runner-style tick loop
    contacts: float  # median number of contacts
    constraint_rows: float  # median number of constraint rows (nefc)


def step_profile(seconds: float = 4.0) -> StepProfile:
    """Run the physics_speed scenario with mujoco.mj_step timed, to split the step into MuJoCo and Python."""
    import mujoco

    raw = mujoco.mj_step
    spent = [0.0, 0]

    def timed(m, d, nstep=1):
        start = time.perf_counter()
        raw(m, d, nstep)
        spent[0] += time.perf_counter() - start
        spent[1] += nstep

    sim = make_sim(0)
    q0 = sim.arm.joint_positions()
    q1 = q0 + np.array([0.8, 0.3, -0.3, 0.5, 0.4, 1.0])
    contacts, rows = [], []
    mujoco.mj_step = timed
    try:
        wall = time.perf_counter()
        while sim.clock.now() < seconds:
            if sim.arm.status() != MotionStatus.MOVING:
                q = sim.arm.joint_positions()
                sim.arm.move_joint(joint_move(q, q1 if np.allclose(q, q0, atol=0.05) else q0))
            sim.step(TICK)
            contacts.append(sim.world.data.ncon)
            rows.append(sim.world.data.nefc)
        wall = time.perf_counter() - wall
    finally:
        mujoco.mj_step = raw
    steps = spent[1]
    return StepProfile(spent[0] / steps * 1e6, (wall - spent[0]) / steps * 1e6,
                       float(np.median(contacts)), float(np.median(rows)))


def frame_ms(frames: int = 30) -> tuple[float, float]:
    """Median wall and CPU milliseconds per RGB-D capture (colour + depth + noise)."""
    sim = make_sim(0)
    sim.camera.capture()
    walls, cpus = [], []
    for _ in range(frames):
        sim.step(TICK)
        wall, cpu = time.perf_counter(), time.process_time()
        sim.camera.capture()
        walls.append((time.perf_counter() - wall) * 1e3)
        cpus.append((time.process_time() - cpu) * 1e3)
    sim.close()
    return statistics.median(walls), statistics.median(cpus)


def main(argv: list[str] | None = None) -> int:
    """Print the benchmark table and the summary line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100, help="randomised pick-and-place episodes (all 7 pieces)")
    parser.add_argument("--slip-runs", type=int, default=100, help="pick-and-place runs with an injected slip")
    args = parser.parse_args(argv)
    from tqdm import tqdm

    speeds = [physics_speed() for _ in range(3)]
    speed_wall = statistics.median(w for w, _ in speeds)
    speed = statistics.median(c for _, c in speeds)
    profiles = [step_profile() for _ in range(3)]
    frame, frame_cpu = frame_ms()
    success = 0
    pieces_ok = 0
    failures: Counter = Counter()
    failed_seeds = []
    for seed in tqdm(range(args.runs), desc="pick-place", file=sys.stderr):
        placed, total, why = pick_place_episode(seed)
        pieces_ok += placed
        success += placed == total
        failures += why
        if placed != total:
            failed_seeds.append(seed)
    slips = [slip_episode(seed) for seed in tqdm(range(args.slip_runs), desc="slip", file=sys.stderr)]
    drops = sum(slips)
    load = os.getloadavg()[0]
    print(f"{'machine load (1 min average) / CPU cores':45s} {load:5.1f} / {os.cpu_count()}")
    print(f"{'physics speed, sim s per CPU s (median of 3)':45s} {speed:8.1f}")
    print(f"{'physics speed, sim s per wall s (median of 3)':45s} {speed_wall:8.1f}")
    print(f"{'  per 2 ms step: in mj_step, wall us (median)':45s} {statistics.median(p.mj_step for p in profiles):8.1f}")
    print(f"{'  per 2 ms step: controllers + tick loop, us':45s} {statistics.median(p.python for p in profiles):8.1f}")
    print(f"{'  contacts / constraint rows (median)':45s} {profiles[0].contacts:5.0f} / {profiles[0].constraint_rows:.0f}")
    print(f"{'RGB-D frame, wall ms (median of 30)':45s} {frame:8.1f}")
    print(f"{'RGB-D frame, CPU ms (median of 30)':45s} {frame_cpu:8.1f}")
    print(f"{'pick-place episodes, all 7 pieces placed':45s} {success:5d}/{args.runs}")
    print(f"{'pieces placed within 5 mm / 5 deg':45s} {pieces_ok:5d}/{args.runs * 7}")
    for reason, count in failures.most_common():
        print(f"{'  failed piece: ' + reason:45s} {count:5d}")
    if failed_seeds:
        print(f"{'  seeds of the failed episodes':45s} {failed_seeds}")
    print(f"{'injected transport slips that dropped the piece':45s} {drops:5d}/{args.slip_runs}")
    if drops < args.slip_runs:
        print(f"{'  seeds where the piece was not dropped':45s} {[s for s, ok in enumerate(slips) if not ok]}")
    print(f"physics {speed:.1f}x real time; frame {frame:.1f} ms; pick-place {success}/{args.runs}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
