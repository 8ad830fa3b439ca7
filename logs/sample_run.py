"""A scripted assembly run that exercises every channel of a run log, for tests, the benchmark and the docs.

It is not a simulation: a fixed tree (one Sequence of skills per piece) whose leaves take scripted times,
joint angles that follow smooth curves, a synthetic camera image and map, and one grasp slip with its
failure and retry. Events go to the logger exactly as the runner would send them, at the default rates.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from logs.records import (
    GraspPlanRecord,
    PieceTrack,
    PlacedPiece,
    PlacementDecision,
    Pose,
    Transform,
    TreeNodeInfo,
    WorldSnapshot,
)
from logs.writer import LogConfig, RunLogger, open_run_log
from trees.engine.events import StatusChange, TickEvent
from trees.engine.status import Status
from world_model.failures import Failure, FailureCategory, FaultEvent
from world_model.robot.tooling import D435I

SKILLS: tuple[tuple[str, str, float], ...] = (
    ("perceive", "Perceive", 1.5),
    ("choose_placement", "ChoosePlacement", 0.3),
    ("plan_grasp", "PlanGrasp", 0.6),
    ("place", "Place", 6.0),
    ("verify", "Verify", 1.2),
)
JOINT_NAMES: tuple[str, ...] = tuple(f"joint_{i}" for i in range(1, 7))
# One solution of the cube in a buildable order (pieces lowered straight down), as world_model.puzzle's solver
# and find_order give it; fixed here so the sample run needs no search.
CUBE_SOLUTION: tuple[PlacedPiece, ...] = (
    PlacedPiece("V", 3, ((1, 1, 0), (2, 0, 0), (2, 1, 0))),
    PlacedPiece("L", 5, ((0, 2, 0), (0, 2, 1), (1, 2, 0), (2, 2, 0))),
    PlacedPiece("P", 0, ((0, 0, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0))),
    PlacedPiece("A", 8, ((0, 1, 1), (0, 1, 2), (0, 2, 2), (1, 1, 1))),
    PlacedPiece("B", 5, ((1, 1, 2), (1, 2, 1), (1, 2, 2), (2, 2, 1))),
    PlacedPiece("Z", 8, ((2, 0, 1), (2, 1, 1), (2, 1, 2), (2, 2, 2))),
    PlacedPiece("T", 2, ((0, 0, 2), (1, 0, 1), (1, 0, 2), (2, 0, 2))),
)
CUBE_CELLS = tuple((x, y, z) for z in range(3) for y in range(3) for x in range(3))


@dataclass(frozen=True, slots=True)
class SampleTree:
    """The scripted tree: nodes and, per piece, the node id of its Sequence and of each skill leaf."""

    nodes: tuple[TreeNodeInfo, ...]
    piece_ids: dict[str, int]
    skill_ids: dict[tuple[str, str], int]


def sample_tree(pieces: tuple[str, ...]) -> SampleTree:
    """A root Sequence 'assemble' with one Sequence per piece of the five skills each."""
    nodes = [TreeNodeInfo(0, None, "assemble", "assemble", "Sequence", {}, "control")]
    piece_ids: dict[str, int] = {}
    skill_ids: dict[tuple[str, str], int] = {}
    for letter in pieces:
        pid = len(nodes)
        piece_ids[letter] = pid
        nodes.append(TreeNodeInfo(pid, 0, f"piece_{letter}", f"assemble/piece_{letter}", "Sequence",
                                  {"piece": letter}, "control"))
        for name, type_name, duration in SKILLS:
            sid = len(nodes)
            skill_ids[(letter, name)] = sid
            nodes.append(TreeNodeInfo(sid, pid, name, f"assemble/piece_{letter}/{name}", type_name,
                                      {"piece": letter, "nominal_s": duration}, "action"))
    return SampleTree(tuple(nodes), piece_ids, skill_ids)


def _segments(pieces: tuple[str, ...], slip_piece: str | None) -> Iterator[tuple[str, str, float, bool]]:
    """(piece, skill, duration, succeeds) in execution order; the slip repeats the piece's grasp and place."""
    for letter in pieces:
        for name, _type, duration in SKILLS:
            if letter == slip_piece and name == "place":
                yield letter, name, duration * 0.5, False
                yield letter, "plan_grasp", SKILLS[2][2], True
            yield letter, name, duration, True


def _image(t: float, h: int = 480, w: int = 640) -> np.ndarray:
    """A smooth synthetic colour frame (a table-like gradient with a moving square)."""
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.empty((h, w, 3), np.uint8)
    img[..., 0] = (120 + 60 * np.sin(xx / 90.0 + t)).astype(np.uint8)
    img[..., 1] = (110 + 40 * np.cos(yy / 70.0)).astype(np.uint8)
    img[..., 2] = 90
    x0 = int((w - 80) * (0.5 + 0.5 * math.sin(t / 3)))
    img[200:280, x0:x0 + 80] = (200, 60, 50)
    return img


def _depth(t: float, rng: np.random.Generator, h: int = 480, w: int = 640) -> np.ndarray:
    """A synthetic depth frame (m) with the D435i's 2 mm noise, which is what makes real depth costly to store."""
    yy, xx = np.mgrid[0:h, 0:w]
    clean = 0.45 + 0.0002 * yy + 0.01 * np.sin(xx / 50.0 + t)
    return (clean + rng.normal(0.0, D435I.depth_noise_sigma, (h, w))).astype(np.float32)


def drive(logger: RunLogger | None, duration_s: float, rate_hz: float = 10.0, joint_hz: float = 50.0,
          camera: bool = True, camera_hz: float = 1.0, seed: int = 0,
          step: Callable[[float], None] | None = None,
          capture: Callable[[float], tuple[np.ndarray, np.ndarray]] | None = None) -> int:
    """Play the scripted run for `duration_s` of run time into `logger` (None: do the same work without
    logging, for timing). Returns the number of root ticks. The script loops over the pieces if needed.

    `step(dt)` is called before every tick but the first (e.g. a simulator's physics) and `capture(t)` gives
    the camera frames (rgb, depth in m) instead of the synthetic ones, so a benchmark can include real work."""
    rng = np.random.default_rng(seed)
    letters = tuple(p.piece for p in CUBE_SOLUTION)
    tree = sample_tree(letters)
    if logger is not None:
        logger.log_tree(tree.nodes, "assemble_cube", 0.0)
        logger.log_robot_description("<robot name=\"m0609\"><link name=\"base_link\"/></robot>", 0.0)
        logger.log_transforms(0.0, [Transform("world", "base_link"), Transform("base_link", "table")],
                              static=True)
    status: dict[int, Status] = {n.id: Status.IDLE for n in tree.nodes}
    placed: list[PlacedPiece] = []
    cloud = rng.normal(size=(4000, 3)) * (0.2, 0.2, 0.01) + (0.45, 0.0, 0.0)
    dt_tick, dt_joint = 1.0 / rate_hz, 1.0 / joint_hz
    segments = list(_segments(letters, slip_piece="L"))
    seg_index, seg_end = 0, 0.0
    ticks, t, next_joint, next_frame = 0, 0.0, 0.0, 0.0

    def change(node_id: int, new: Status, now: float) -> None:
        old = status[node_id]
        if old is new:
            return
        status[node_id] = new
        if logger is not None:
            logger.on_status_change(StatusChange(node_id, tree.nodes[node_id].path, old, new, now))

    def world(now: float) -> WorldSnapshot:
        done = {p.piece for p in placed}
        tracks = tuple(PieceTrack(p.piece, "placed" if p.piece in done else "on_table",
                                  Pose((0.3 + 0.04 * i, 0.32, 0.0125), (0.0, 0.0, 0.0, 1.0)),
                                  tuple(float(v) for v in np.diag([1e-6] * 3 + [1e-4] * 3).ravel()), now)
                       for i, p in enumerate(CUBE_SOLUTION))
        return WorldSnapshot("cube", CUBE_CELLS, tuple(placed), tracks, {"plan": f"{len(placed)} placed"})

    while t < duration_s:
        # Joint states and frames at their own rate between ticks.
        while next_joint <= t + 1e-9:
            q = [0.6 * math.sin(0.4 * next_joint + k) for k in range(6)]
            if logger is not None:
                logger.log_joint_state(next_joint, JOINT_NAMES, q, [0.24 * math.cos(0.4 * next_joint + k)
                                                                    for k in range(6)])
                logger.log_transforms(next_joint, [Transform("base_link", f"link_{k + 1}", (0.0, 0.0, 0.1 * k))
                                                   for k in range(6)])
            next_joint += dt_joint
        if camera and t >= next_frame:
            # The frames exist with or without a logger (the camera driver renders them), so time them in both.
            rgb, depth = capture(t) if capture is not None else (_image(t), _depth(t, rng))
            if logger is not None:
                logger.log_camera(t, rgb, depth, D435I.intrinsics)
                logger.log_map(t, cloud)
            next_frame = t + 1.0 / camera_hz
        ticks += 1
        if t >= seg_end:
            piece, skill, duration, ok = segments[seg_index % len(segments)]
            prev_piece, prev_skill, _, prev_ok = segments[(seg_index - 1) % len(segments)]
            if seg_index > 0:
                change(tree.skill_ids[(prev_piece, prev_skill)], Status.SUCCESS if prev_ok else Status.FAILURE, t)
                if not prev_ok and logger is not None:
                    logger.on_failure(Failure(t, FailureCategory.GRASP, "slip", tree.nodes[
                        tree.skill_ids[(prev_piece, prev_skill)]].path, "object lost during transport", prev_piece))
                if prev_skill == "verify":
                    placed.append(next(p for p in CUBE_SOLUTION if p.piece == prev_piece))
                    if len(placed) == len(CUBE_SOLUTION):
                        placed.clear()
                    change(tree.piece_ids[prev_piece], Status.SUCCESS, t)
                    for name, _type, _d in SKILLS:
                        change(tree.skill_ids[(prev_piece, name)], Status.IDLE, t)
            if logger is not None:
                logger.log_world(t, world(t))
            change(0, Status.RUNNING, t)
            change(tree.piece_ids[piece], Status.RUNNING, t)
            change(tree.skill_ids[(piece, skill)], Status.RUNNING, t)
            if logger is not None:
                if skill == "choose_placement":
                    p = next(p for p in CUBE_SOLUTION if p.piece == piece)
                    q = float(rng.uniform(0.2, 0.9))
                    logger.log_placement(t, PlacementDecision(piece, p.orientation, p.cells[0], "dqn",
                                                              int(rng.integers(2484)), q, int(rng.integers(5, 300)),
                                                              ((1, q), (2, q - 0.1), (3, q - 0.2))))
                elif skill == "plan_grasp":
                    logger.log_grasp_plan(t, GraspPlanRecord(piece, "grasp", True, "", Pose((0.3, 0.32, 0.0125)),
                                                             Pose((0.48, 0.0, 0.04)), 0.03, JOINT_NAMES,
                                                             tuple(tuple(rng.uniform(-1, 1, 6)) for _ in range(4)),
                                                             (0.0, 1.0, 2.0, 3.0)))
                elif skill == "place" and not ok:
                    logger.on_fault(FaultEvent(t + duration * 0.9, "grasp_slip", "gripper", {"at": "transport"},
                                               "fingers opened 5 mm"))
                logger.log_console("INFO", f"{piece}: {skill}", "soma.runner", t)
            seg_end = t + duration
            seg_index += 1
        if logger is not None:
            logger.on_tick(TickEvent(ticks, t, Status.RUNNING))
        t = ticks * dt_tick
        if step is not None:
            step(dt_tick)
    return ticks


def write_sample_run(path: str | Path, duration_s: float = 60.0, config: LogConfig | None = None,
                     camera: bool = True) -> Path:
    """Write the scripted run of `duration_s` seconds to an MCAP file and return its path."""
    with open_run_log(path, "sample_assembly", config) as logger:
        drive(logger, duration_s, camera=camera)
        logger.set_outcome("success")
    return Path(path)
