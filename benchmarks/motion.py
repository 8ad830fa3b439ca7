"""Benchmark: seeded pick-and-place tasks over the real cell layout, the naive planner against the guarded one.

Task families (every task is geometrically feasible: some grasp inserts the piece without touching the
partial assembly, and its target orientation can rest on the table):
  direct    the piece already lies in its target's rest class, anywhere in the staging area, any yaw;
  regrasp   it lies in another stable class from which tilted places on the regrasp stand reach the target's;
  wrist     direct, but 0.36-0.44 m from the base, where elbow-down top-down poses have J5 near 0;
  limits    direct, starting with J6 at 330-345 deg, so the nearest IK equivalents sit near the J6 limit;
  shoulder  direct, starting from a back-shoulder configuration (arm reaching over the base).
Naive: one IK solution per pose (the nearest to the current joints), hardware limits only, no guard, no
collision checks, no regrasp, the first grasp. Guarded: skills.motion.pick_place.
Every plan is validated independently: software limits (default margins), velocity/acceleration limits,
the guard on every straight move and where each joint move ends, fcl collisions at every executed sample
and at fill-ins every 0.25 deg of joint motion (each configuration checked exactly, nothing certified by
bounds: independent of the planner's coarse-to-fine path check), and the piece's final cells. Planning time is wall clock and process CPU time (the machine is shared).

    .venv/bin/python benchmarks/motion.py [--n 500] [--seed 0]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from skills.motion.grasps import CUBE, rest_classes, stable_classes
from skills.motion.insertion import insertion_grasps
from skills.motion.pick_place import (
    PickPlacePlan,
    PickPlacePlanner,
    PickPlaceTask,
    PieceOnTable,
    cube_centers_in,
    piece_pose_on_table,
    plan_naive,
)
from skills.motion.regrasp import minimum_regrasps, target_classes
from skills.motion.singularity_guard import joint_move_violations, violations
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.puzzle.placements import placements
from world_model.puzzle.rotations import ROTATIONS
from world_model.robot.collision_scene import CollisionScene, CubeSet
from world_model.robot.joint_limits import DEFAULT_LIMITS
from world_model.robot.kinematics import M0609Kinematics

CUBE_FIGURE = [(x, y, z) for x in range(3) for y in range(3) for z in range(3)]
HOME = np.deg2rad([0.0, 0.0, 90.0, 0.0, 90.0, 0.0])
FAMILIES = (("direct", 0.40), ("regrasp", 0.25), ("wrist", 0.15), ("limits", 0.10), ("shoulder", 0.10))


@dataclass
class Outcome:
    """What the validator found in one plan."""

    planned: bool
    ok: bool = False
    limit_violations: int = 0
    singular: int = 0
    collisions: int = 0
    misplaced: bool = False
    note: str = ""
    max_drop: float = 0.0  # m: the highest a tilted place released the piece above the stand's top


def _class(rotation_index: int) -> tuple[int, int, int]:
    return tuple(int(v) for v in ROTATIONS[rotation_index].T @ np.array([0, 0, -1]))


def _staging_point(rng, radius: tuple[float, float] | None = None) -> tuple[float, float]:
    area = DEFAULT_LAYOUT.staging
    for _ in range(1000):
        x = rng.uniform(area.center[0] - area.size[0] / 2 + 0.04, area.center[0] + area.size[0] / 2 - 0.08)
        y = rng.uniform(area.center[1] - area.size[1] / 2 + 0.04, area.center[1] + area.size[1] / 2 - 0.08)
        if radius is None or radius[0] <= math.hypot(x, y) <= radius[1]:
            return (x, y)
    raise RuntimeError("no staging point in that radius band")


def _back_shoulder_starts(kin: M0609Kinematics) -> list[np.ndarray]:
    """Collision-free, non-singular back-shoulder configurations holding the tool down above the cell."""
    scene = CollisionScene(kin)
    starts = []
    for x, y in ((0.30, 0.10), (0.30, -0.10), (0.35, 0.25), (0.25, -0.25)):
        pose = np.eye(4)
        pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
        pose[:3, 3] = (x, y, 0.35)
        for sol in kin.ik(pose, reference_q=HOME):
            if sol.sol_space >= 4 and not violations(sol.q, kin.limits) and not scene.in_collision(sol.q, 0.02):
                starts.append(sol.q)
    return starts


def make_tasks(n: int, seed: int, kin: M0609Kinematics) -> list[tuple[str, PickPlaceTask]]:
    """n feasible tasks, families in the fixed proportions, deterministic for a seed."""
    rng = np.random.default_rng(seed)
    names = [f for f, _ in FAMILIES]
    weights = np.array([w for _, w in FAMILIES])
    back = _back_shoulder_starts(kin)
    tasks: list[tuple[str, PickPlaceTask]] = []
    while len(tasks) < n:
        family = names[rng.choice(len(names), p=weights)]
        letter = PIECE_LETTERS[rng.integers(len(PIECE_LETTERS))]
        options = placements(letter, CUBE_FIGURE)
        target = options[rng.integers(len(options))]
        z0 = min(c[2] for c in target.cells)
        columns = {(c[0], c[1]) for c in target.cells}
        placed = [c for c in CUBE_FIGURE if c[2] < z0 and c not in target.cells]
        placed += [c for c in CUBE_FIGURE if c[2] >= z0 and c not in target.cells and (c[0], c[1]) not in columns
                   and c[2] <= z0 and rng.random() < 0.3]
        placed = tuple(c for c in placed if not ((c[0], c[1]) in columns and c[2] > z0))
        if not insertion_grasps(letter, target.orientation, target.anchor, placed):
            continue
        goals = target_classes(letter, target.orientation)
        stable = stable_classes(letter)
        inside = [k for k in stable if k in goals]
        outside = [k for k in stable if k not in goals and minimum_regrasps(letter, k, target.orientation) is not None]
        if not inside or (family == "regrasp" and not outside):
            continue
        key = (outside if family == "regrasp" else inside)[rng.integers(len(outside if family == "regrasp" else inside))]
        rotation = rest_classes(letter)[key][rng.integers(4)]
        position = _staging_point(rng, (0.36, 0.44) if family == "wrist" else None)
        piece = PieceOnTable(letter, int(rotation), position, float(rng.uniform(-math.pi, math.pi)))
        start = HOME.copy()
        if family == "limits":
            start[5] = math.radians(rng.uniform(330.0, 345.0))
        elif family == "shoulder":
            start = back[rng.integers(len(back))].copy()
        tasks.append((family, PickPlaceTask(piece, target, placed, start)))
    return tasks


VALIDATION_STEP = math.radians(0.25)


def _dense(positions: np.ndarray, step: float = VALIDATION_STEP) -> np.ndarray:
    """The executed samples with linear fill-ins so that no joint moves more than `step` between rows: the
    validator checks every row exactly and certifies nothing in between (independent of the planner's check)."""
    deltas = np.diff(positions, axis=0)
    pieces = np.maximum(1, np.ceil(np.max(np.abs(deltas), axis=1) / step).astype(int))
    segment = np.repeat(np.arange(len(deltas)), pieces)
    fraction = (np.arange(len(segment)) - (np.cumsum(pieces) - pieces)[segment] + 1) / pieces[segment]
    return np.vstack([positions[:1], positions[segment] + fraction[:, None] * deltas[segment]])


def validate(plan: PickPlacePlan, task: PickPlaceTask, scene: CollisionScene) -> Outcome:
    """Independent checks of a plan against the software limits, the guard, collisions and the target."""
    out = Outcome(planned=plan.ok)
    if not plan.ok:
        out.note = plan.reason
        return out
    letter = task.piece.letter
    origin = np.asarray(DEFAULT_LAYOUT.assembly_origin)
    assembly = [origin + (np.asarray(c, float) + 0.5) * CUBE for c in task.placed_cells]
    piece_pose = piece_pose_on_table(task.piece)
    piece_cubes = cube_centers_in(piece_pose, letter)
    transfers = iter(plan.transfers)
    transfer = next(transfers)
    for segment in plan.segments:
        traj = segment.trajectory
        lo, hi = DEFAULT_LIMITS.soft_lower, DEFAULT_LIMITS.soft_upper
        if np.any(traj.positions < lo - 1e-9) or np.any(traj.positions > hi + 1e-9):
            out.limit_violations += 1
        if traj.velocity_ratio > 1 + 1e-6 or traj.acceleration_ratio > 1 + 1e-6:
            out.limit_violations += 1
        guard = violations(traj.positions, DEFAULT_LIMITS) if segment.kind == "line" else \
            joint_move_violations(traj.positions, DEFAULT_LIMITS)
        if any(not r.startswith("joint limit") for r in guard):
            out.singular += 1
        held = None
        if segment.holding:
            held = cube_centers_in(np.linalg.inv(transfer.tcp_in_piece), letter)
        table = {} if segment.holding else {"piece": CubeSet(piece_cubes, piece_pose[:3, :3])}
        scene.set_cell_contents(table, assembly)
        scene.set_held(held)
        if scene.first_contact(_dense(traj.positions), segment.finger_half_opening) is not None:
            out.collisions += 1
        if segment.gripper_after == "open":
            piece_pose = transfer.place_pose @ np.linalg.inv(transfer.tcp_in_piece)
            piece_cubes = cube_centers_in(piece_pose, letter)
            if not transfer.insertion:  # a tilted place releases 2 mm above the stand: the piece drops onto it
                stand_top = DEFAULT_LAYOUT.regrasp_stand.top_z(DEFAULT_LAYOUT.table_height)
                drop = piece_cubes[:, 2].min() - (stand_top + CUBE / 2)
                out.max_drop = max(out.max_drop, float(drop))
                piece_cubes[:, 2] -= drop
            transfer = next(transfers, transfer)
    expected = np.array(sorted(tuple(origin + (np.asarray(c, float) + 0.5) * CUBE) for c in task.target.cells))
    got = np.array(sorted(tuple(c) for c in piece_cubes))
    out.misplaced = got.shape != expected.shape or float(np.max(np.abs(got - expected))) > 1e-3
    out.ok = not (out.limit_violations or out.singular or out.collisions or out.misplaced)
    return out


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=500, help="number of tasks (default 500)")
    parser.add_argument("--seed", type=int, default=0, help="task seed (default 0)")
    args = parser.parse_args()
    kin = M0609Kinematics()
    naive_kin = M0609Kinematics(DEFAULT_LIMITS.with_margins_deg((0, 0, 0, 0, 0, 0)))
    planner = PickPlacePlanner(kin)
    scene = CollisionScene(M0609Kinematics())
    tasks = make_tasks(args.n, args.seed, kin)
    rows = {"naive": [], "guarded": []}
    for family, task in tqdm(tasks, desc="tasks", unit="task"):
        for name in ("naive", "guarded"):
            wall, cpu = time.perf_counter(), time.process_time()
            plan = plan_naive(task, naive_kin) if name == "naive" else planner.plan(task)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            outcome = validate(plan, task, scene)
            graph_min = minimum_regrasps(task.piece.letter, _class(task.piece.rotation), task.target.orientation)
            rows[name].append((family, outcome, plan, wall, cpu, graph_min))
    print(f"\n{len(tasks)} tasks, seed {args.seed}; families: "
          + ", ".join(f"{f} {sum(1 for x, _ in tasks if x == f)}" for f, _ in FAMILIES))
    header = (f"{'planner':8} {'success':>9} {'planned':>8} {'limit viol':>10} {'singular':>9} {'collide':>8} "
              f"{'misplaced':>9} {'regrasps':>9} {'=graph min':>10} {'med ms':>7} {'med cpu':>8} "
              f"{'ms/p&p':>7} {'path rad':>8}")
    print(header)
    for name, data in rows.items():
        outcomes = [o for _, o, *_ in data]
        plans = [p for _, _, p, *_ in data]
        ok = sum(o.ok for o in outcomes)
        regrasps = sum(p.regrasps for p, o in zip(plans, outcomes, strict=True) if o.ok)
        at_min = sum(1 for (_, o, p, _, _, g) in data if o.ok and p.regrasps == g)
        walls = [w * 1e3 for *_, w, _, _ in data]
        cpus = [c * 1e3 for *_, c, _ in data]
        per_pp = [w * 1e3 / max(1, len(p.transfers)) for (_, o, p, w, _, _) in data if p.ok]
        paths = [p.joint_path_length() for p in plans if p.ok]
        print(f"{name:8} {ok:>5}/{len(data):<3} {sum(o.planned for o in outcomes):>8} "
              f"{sum(o.limit_violations > 0 for o in outcomes):>10} {sum(o.singular > 0 for o in outcomes):>9} "
              f"{sum(o.collisions > 0 for o in outcomes):>8} {sum(o.misplaced for o in outcomes if o.planned):>9} "
              f"{regrasps:>9} {at_min:>6}/{ok:<3} {_median(walls):>7.1f} {_median(cpus):>8.1f} "
              f"{_median(per_pp):>7.1f} {_median(paths):>8.2f}")
    print("\nsuccess by family:")
    for family, _ in FAMILIES:
        parts = []
        for name, data in rows.items():
            sel = [o for f, o, *_ in data if f == family]
            parts.append(f"{name} {sum(o.ok for o in sel)}/{len(sel)}")
        print(f"  {family:9} " + ", ".join(parts))
    guard_actions: dict[str, int] = {}
    for _, _, plan, *_ in rows["guarded"]:
        for d in plan.decisions:
            guard_actions[d.action.value] = guard_actions.get(d.action.value, 0) + 1
    print("guard decisions (guarded): " + ", ".join(f"{k} {v}" for k, v in sorted(guard_actions.items())))
    failures: dict[str, int] = {}
    for _, o, *_ in rows["guarded"]:
        if not o.ok:
            why = o.note.split(":")[0] if not o.planned else "validation"
            failures[why] = failures.get(why, 0) + 1
    if failures:
        print("guarded failures: " + ", ".join(f"{k} {v}" for k, v in failures.items()))
    drops = [o.max_drop for _, o, p, *_ in rows["guarded"] if o.ok and p.regrasps]
    if drops:
        print(f"tilted places on the stand: release above its top at most {1000 * max(drops):.1f} mm "
              f"(median {1000 * _median(drops):.1f} mm over {len(drops)} regrasp plans)")
    ok_g = sum(o.ok for _, o, *_ in rows["guarded"])
    ok_n = sum(o.ok for _, o, *_ in rows["naive"])
    print(f"guarded: {ok_g}/{len(tasks)} ok, naive: {ok_n}/{len(tasks)} ok")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
