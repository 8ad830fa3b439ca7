"""Perception on randomised simulated scenes (drivers.sim: the paper's domain randomisation, 2 mm depth noise).

Per scene: a fresh seeded episode; hand-eye calibration from 12 robot poses above the scene's chessboard
(Tsai-Lenz refined on the corner reprojection error, the board found in the simulator's rendered frames); wrist views of the
staging area (5-frame bursts, filtered; every `--tipped-every`-th scene has one piece tipped 30 deg onto
an edge, as pieces knocked over in the missions lie; every `--touching-every`-th scene, offset by 2, has one
piece slid against its nearest neighbour until they touch), each view's believed pose perturbed by an arm pose error
(1.5 mm, 0.2 deg per axis, standard deviation) that multi-view registration must remove; then detection:
identification and 6-D pose of the seven pieces. Every `--assembly-every`-th scene also builds a random
partial assembly (pieces set straight into the figure) and verifies it: occupancy of the 27 cells and the
pose error of the last piece placed. Ground truth is read by this script only, to score.

Identification and pose are also reported for the tipped pieces, the touching ones, and the partly hidden
ones (no view saw at least 10 % of their camera-facing surface: other pieces in front of it), and the load
average is printed with the wall and CPU time per view, so a figure from the shared machine can be read.
Prints medians (the machine is shared and noisy) and ends with
`identification <a>%; pose median <p> mm <q> deg; <t> ms per view`, where ms per view is the detection cost
(filtering the burst, table removal, segmentation, identification and registration of every piece) divided
by the number of views; multi-view map registration is timed on its own line.
Usage: python benchmarks/perception.py [--scenes 200] [--views 4] [--assembly-every 4] [--tipped-every 4]
       [--touching-every 4] [--seed 0]

`--missions N` instead runs the cube mission on the camera for N seeds (trees/missions/assemble_cube.yaml with
`perception: camera` and the hand-eye calibration driven on the scene's chessboard first) and scores every
observation the skills received against ground truth: the errors the skills really act on; each seed is also
run on the test-only ground-truth oracle for comparison.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "perception"))

import numpy as np  # noqa: E402
from scene_render import placed_cells, placed_pose, random_partial_assembly  # noqa: E402
from sim_harness import STAGING_CENTRE, SimCell, orbit_poses, push_together  # noqa: E402
from tqdm import tqdm  # noqa: E402

from skills.perception.calibration import hand_eye_error  # noqa: E402
from skills.perception.cloud import view_points  # noqa: E402
from skills.perception.depth_filter import clean_burst  # noqa: E402
from skills.perception.detection import DetectionSettings, detect_pieces  # noqa: E402
from skills.perception.multiview import register_views  # noqa: E402
from skills.perception.piece_models import piece_model, symmetric_rotation_error  # noqa: E402
from skills.perception.rigid import apply, from_rotvec, make_transform  # noqa: E402
from skills.perception.verification import CellState, cell_occupancy, check_placement  # noqa: E402
from skills.perception.views import DepthView  # noqa: E402
from world_model.cell_layout import DEFAULT_LAYOUT  # noqa: E402

ARM_POSE_ERROR = (0.0015, np.radians(0.2))
PARTLY_HIDDEN = 0.10  # a piece counts as partly hidden when no view saw this fraction of its facing surface
IDENTIFIED_WITHIN = 0.010  # a detection counts as the right piece if its centroid is this close (m)
ASSEMBLY_AZIMUTHS = (150.0, 210.0, 270.0, 330.0)
ALL_CELLS = [(i, j, k) for i in range(3) for j in range(3) for k in range(3)]
_STAGING = DEFAULT_LAYOUT.staging
# The perceive skill knows which area it looks at: the staging area and a 3 cm margin.
STAGING_SETTINGS = DetectionSettings(
    xy_min=(_STAGING.center[0] - _STAGING.size[0] / 2 - 0.03, _STAGING.center[1] - _STAGING.size[1] / 2 - 0.03),
    xy_max=(_STAGING.center[0] + _STAGING.size[0] / 2 + 0.03, _STAGING.center[1] + _STAGING.size[1] / 2 + 0.03),
)


def capture(cell: SimCell, poses, mounting) -> tuple[list[DepthView], list[np.ndarray], float]:
    """Bursts from each reachable pose: filtered views, the true camera poses, and the filtering time (s)."""
    views, truths, filtering = [], [], 0.0
    for pose in poses:
        if not cell.move_flange(pose @ np.linalg.inv(mounting)):
            continue
        frames = [cell.sim.camera.capture() for _ in range(5)]
        start = time.perf_counter()
        depth, rgb = clean_burst([f.depth for f in frames], [f.rgb for f in frames])
        filtering += time.perf_counter() - start
        flange = cell.flange_pose()
        views.append(DepthView(depth, rgb, cell.sim.camera.intrinsics, flange @ mounting))
        truths.append(flange @ cell.true_mounting())
    return views, truths, filtering


def tip_one_piece(cell: SimCell, rng, tilt_deg: float = 30.0) -> str:
    """What the missions meet besides pieces lying flat: the piece with the most room around it is turned by
    `tilt_deg` about a random horizontal axis and lowered onto the table (a piece knocked onto an edge, or
    leaning on something); the views are taken without physics, so it stays so. Returns its letter."""
    poses = cell.piece_poses()
    letters = sorted(poses)
    centres = np.array([poses[k][:3, 3] for k in letters])
    gap = [min(np.linalg.norm(centres[i, :2] - centres[j, :2]) for j in range(len(letters)) if j != i)
           for i in range(len(letters))]
    letter = letters[int(np.argmax(gap))]
    pose = poses[letter].copy()
    axis_angle = rng.uniform(0, np.pi)
    axis = np.array([np.cos(axis_angle), np.sin(axis_angle), 0.0])
    pose[:3, :3] = from_rotvec(axis * np.radians(tilt_deg)) @ pose[:3, :3]
    model = piece_model(letter)
    size = cell.sim.ground_truth().domain.pieces[letter].cube_size
    lowest = np.min((model.surface * size / model.cube_size) @ pose[:3, :3].T, axis=0)[2]
    pose[2, 3] = cell.table_z() - lowest + 0.0005
    cell.set_piece_pose(letter, pose)
    return letter


def hidden_fraction(letter: str, pose: np.ndarray, views, cube_size: float) -> float:
    """Scoring only: of the piece's model points that some view faces and images, the fraction with something
    else nearer in front of them in every such view (how much of the piece no view saw)."""
    model = piece_model(letter, cube_size)
    surface = apply(pose, model.surface[::2])
    normals = model.normals[::2] @ pose[:3, :3].T
    imaged = np.zeros(len(surface), dtype=bool)
    seen = np.zeros(len(surface), dtype=bool)
    for view in views:
        local = apply(np.linalg.inv(view.camera_to_base), surface)
        k = view.intrinsics
        z = local[:, 2]
        facing = np.einsum("ij,ij->i", normals, view.camera_to_base[:3, 3] - surface) > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.round(k.fx * local[:, 0] / z + k.cx).astype(int)
            v = np.round(k.fy * local[:, 1] / z + k.cy).astype(int)
        inside = facing & (z > 0) & (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
        observed = np.zeros(len(surface))
        observed[inside] = view.depth[v[inside], u[inside]]
        in_front = inside & (observed > 0) & (observed < z - 0.004)
        # What is in front may be the piece itself (the inner corner of a V): that is not hidden by others.
        front = apply(view.camera_to_base, local[in_front] * (observed[in_front] / z[in_front])[:, None])
        own = model.tree.query(apply(np.linalg.inv(pose), front))[0] < 0.004
        by_others = np.zeros(len(surface), dtype=bool)
        by_others[np.flatnonzero(in_front)[~own]] = True
        imaged |= inside
        seen |= inside & ~by_others
    return 1.0 - float(seen.sum()) / max(1, int(imaged.sum()))


def registration_rms(views, truths) -> float:
    """RMS distance (m) between where the views put their points and where the points truly are."""
    squared = []
    for view, truth in zip(views, truths, strict=True):
        local = view_points(replace(view, camera_to_base=np.eye(4)), 6)[0]
        squared.append(np.sum((apply(view.camera_to_base, local) - apply(truth, local)) ** 2, axis=1))
    return float(np.sqrt(np.mean(np.concatenate(squared))))


def perturb(views, rng):
    """Each view after the first gets an arm pose error (the first anchors the map)."""
    out = [views[0]]
    for view in views[1:]:
        error = make_transform(from_rotvec(rng.normal(0, ARM_POSE_ERROR[1], 3)), rng.normal(0, ARM_POSE_ERROR[0], 3))
        out.append(replace(view, camera_to_base=error @ view.camera_to_base))
    return out


def verify_assembly(cell: SimCell, mounting, rng, stats) -> None:
    """Build a random partial assembly, look at it, and score occupancy and the last piece's pose check."""
    plan = random_partial_assembly(rng, int(rng.integers(1, 7)))
    # The episode's table is off its nominal height: the figure sits on the real table.
    on_table = make_transform(np.eye(3), [0.0, 0.0, cell.table_z() - DEFAULT_LAYOUT.table_height])
    for letter, orientation, anchor in plan:
        cell.set_piece_pose(letter, on_table @ placed_pose(letter, orientation, anchor))
    centre = np.array([*DEFAULT_LAYOUT.cell_center((1, 1, 1))[:2], cell.table_z()])
    views, _, _ = capture(cell, orbit_poses(centre, 5, distance=0.45, azimuths=ASSEMBLY_AZIMUTHS), mounting)
    filled = set().union(*(placed_cells(letter, o, a) for letter, o, a in plan))
    states = cell_occupancy(views, ALL_CELLS)
    for c in ALL_CELLS:
        predicted = states[c] in (CellState.FILLED, CellState.FILLED_BELOW)
        stats["cells"] += 1
        stats["cells_right"] += int(predicted == (c in filled) and states[c] is not CellState.HIDDEN)
    letter, orientation, anchor = plan[-1]
    planned = on_table @ placed_pose(letter, orientation, anchor)
    others = set().union(*(placed_cells(p, o, a) for p, o, a in plan[:-1]))
    check = check_placement(views, letter, planned, others)
    stats["placement_position"].append(check.position_error)
    stats["placement_rotation"].append(check.rotation_error)


def mission_views(seeds: list[int]) -> int:
    """Run the cube mission on the camera for each seed and score what the skills were told (ground truth)."""
    from trees.wiring import build_run, execute
    from world_model.puzzle.pieces import piece_by_name

    look_max, look_centroid, placed_max, mount_t, mount_r, observe_ms = [], [], [], [], [], []
    outcomes = []
    for seed in tqdm(seeds, desc="missions"):
        run = build_run("trees/missions/assemble_cube.yaml", seed=seed, overrides={"perception": "camera",
                                                                                 "log_path": None})
        for node in run.mission.tree:
            if node.type_name == "CalibrateHandEye":
                node.params["mode"] = "calibrate"
        inner = run.cell.observer

        def truth_centres(letter: str, run=run) -> np.ndarray:
            gt = run.backend.ground_truth()
            cells = np.asarray(piece_by_name(letter).cells, float) * gt.domain.pieces[letter].cube_size
            pose = gt.piece_poses[letter]
            return cells @ pose[:3, :3].T + pose[:3, 3]

        def worst(true: np.ndarray, got: np.ndarray) -> float:
            return float(np.max(np.min(np.linalg.norm(true[:, None] - got[None], axis=2), axis=1)))

        class Scored:
            def observe(self, views, letters, inner=inner):
                start = time.process_time()
                out = inner.observe(views, letters)
                observe_ms.append(1000 * (time.process_time() - start) / max(1, len(views)))
                for obs in out:
                    true = truth_centres(obs.letter)
                    look_max.append(worst(true, np.asarray(obs.cube_centres)))
                    look_centroid.append(float(np.linalg.norm(np.mean(obs.cube_centres, 0) - true.mean(0))))
                return out

            def observe_placed(self, views, letter, planned, others, inner=inner):
                obs = inner.observe_placed(views, letter, planned, others)
                if obs is not None:
                    placed_max.append(worst(truth_centres(letter), np.asarray(obs.cube_centres)))
                return obs

        run.cell.observer = Scored()
        report = execute(run)
        t, r = hand_eye_error(run.world.map.camera_mounting, run.backend.ground_truth().camera_mounting)
        mount_t.append(t)
        mount_r.append(r)
        oracle = execute(build_run("trees/missions/assemble_cube.yaml", seed=seed,
                                   overrides={"perception": "ground_truth", "log_path": None}))
        outcomes.append((seed, report, oracle))
    mm, deg = 1000.0, np.degrees(1.0)
    print(f"{'metric (camera missions, vs ground truth)':48s} {'median':>9s} {'p95':>9s} {'max':>9s}")
    for name, values, scale in (("look: worst cube-centre error (mm)", look_max, mm),
                                ("look: centroid error (mm)", look_centroid, mm),
                                ("verify: worst cube-centre error (mm)", placed_max, mm),
                                ("hand-eye translation error (mm)", mount_t, mm),
                                ("hand-eye rotation error (deg)", mount_r, deg),
                                ("observe CPU ms per view", observe_ms, 1.0)):
        v = np.asarray(values) * scale
        print(f"{name:48s} {np.median(v):9.2f} {np.percentile(v, 95):9.2f} {np.max(v):9.2f}")
    print(f"{'seed':>5s} {'camera':>8s} {'verified':>9s} {'failures':>9s} {'robot s':>8s} | {'oracle':>8s} {'verified':>9s} "
          f"{'failures':>9s} {'robot s':>8s}")
    for seed, camera, oracle in outcomes:
        print(f"{seed:5d} " + " | ".join(
            f"{'SUCCESS' if r.success else 'FAILURE':>8s} {r.verified_placed:>7d}/7 {sum(r.failures.values()):9d} "
            f"{r.robot_time:8.1f}" for r in (camera, oracle)))
    done = sum(1 for _, camera, _ in outcomes if camera.success)
    oracle_done = sum(1 for _, _, oracle in outcomes if oracle.success)
    print(f"missions on the camera {done}/{len(outcomes)} (oracle {oracle_done}/{len(outcomes)}); look median "
          f"{np.median(look_max) * mm:.2f} mm worst cube, p95 {np.percentile(look_max, 95) * mm:.2f} mm over "
          f"{len(look_max)} observations")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200, help="randomised scenes (default 200)")
    parser.add_argument("--views", type=int, default=4, help="wrist views of the staging area per scene")
    parser.add_argument("--assembly-every", type=int, default=4, help="verify a partial assembly every N scenes")
    parser.add_argument("--seed", type=int, default=0, help="first scene seed")
    parser.add_argument("--tipped-every", type=int, default=4,
                        help="every N-th scene, one piece is tipped 30 deg onto an edge (default 4)")
    parser.add_argument("--touching-every", type=int, default=4,
                        help="every N-th scene (offset 2 from the tipped ones), one piece is slid against its "
                             "nearest neighbour until they touch (default 4)")
    parser.add_argument("--missions", type=int, default=0,
                        help="instead: run the cube mission on the camera for this many seeds from --seed")
    args = parser.parse_args()
    if args.missions < 0:
        print("error: --missions must be >= 0", file=sys.stderr)
        return 2
    if args.missions:
        return mission_views(list(range(args.seed, args.seed + args.missions)))
    if min(args.scenes, args.views, args.assembly_every, args.tipped_every, args.touching_every) < 1:
        print("error: --scenes, --views, --assembly-every, --tipped-every and --touching-every must be >= 1",
              file=sys.stderr)
        return 2

    load_start = os.getloadavg()
    pieces_total = identified = 0
    # Per kind of piece: [found, total, position errors, rotation errors].
    kinds: dict[str, list] = {k: [0, 0, [], []] for k in ("tipped onto an edge", "touching another piece",
                                                          f"partly hidden (>= {PARTLY_HIDDEN:.0%} unseen)")}
    touching_scenes = 0
    missed: list[tuple[int, str, str]] = []
    position, rotation = [], []
    hand_eye_t, hand_eye_r = [], []
    rms_before, rms_after = [], []
    detect_ms, detect_cpu_ms, register_ms = [], [], []
    assembly = {"cells": 0, "cells_right": 0, "placement_position": [], "placement_rotation": []}
    kinematics = None
    for seed in tqdm(range(args.seed, args.seed + args.scenes), desc="scenes", unit="scene"):
        rng = np.random.default_rng(seed)
        cell = SimCell.create(seed, kinematics=kinematics)
        kinematics = cell.kinematics
        try:
            calibration = cell.hand_eye(rng)
            t_err, r_err = hand_eye_error(calibration.camera_to_flange, cell.true_mounting())
            hand_eye_t.append(t_err)
            hand_eye_r.append(r_err)
            mounting = calibration.camera_to_flange
            tipped = tip_one_piece(cell, rng) if (seed - args.seed) % args.tipped_every == 0 else None
            touching: tuple[str, ...] = ()
            if (seed - args.seed) % args.touching_every == 2 % args.touching_every:
                touching = push_together(cell, rng, tipped) or ()
                touching_scenes += bool(touching)
            centre = np.array([*STAGING_CENTRE[:2], cell.table_z()])
            views, truths, filtering = capture(cell, orbit_poses(centre, args.views), mounting)
            believed = perturb(views, rng)
            start = time.perf_counter()
            registered = register_views(believed)
            register_ms.append((time.perf_counter() - start) * 1000 / len(views))
            rms_before.append(registration_rms(believed, truths))
            rms_after.append(registration_rms(registered.views, truths))
            start, cpu = time.perf_counter(), time.process_time()
            result = detect_pieces(registered.views, STAGING_SETTINGS)
            detect_ms.append((time.perf_counter() - start + filtering) * 1000 / len(views))
            detect_cpu_ms.append((time.process_time() - cpu + filtering) * 1000 / len(views))
            truth = cell.piece_poses()
            found = {d.letter: d for d in result.detections}
            sizes = cell.sim.ground_truth().domain.pieces
            for letter, pose in truth.items():
                pieces_total += 1
                d = found.get(letter)
                flags = (letter == tipped, letter in touching,
                         hidden_fraction(letter, pose, views, sizes[letter].cube_size) >= PARTLY_HIDDEN)
                labels = [name for name, flag in zip(kinds, flags, strict=True) if flag]
                for name in labels:
                    kinds[name][1] += 1
                if d is None or np.linalg.norm(d.pose[:3, 3] - pose[:3, 3]) > IDENTIFIED_WITHIN:
                    missed.append((seed, letter, ", ".join(labels + ["not found" if d is None else "elsewhere"])))
                    continue
                identified += 1
                position.append(float(np.linalg.norm(d.pose[:3, 3] - pose[:3, 3])))
                rotation.append(symmetric_rotation_error(piece_model(letter), pose[:3, :3], d.pose[:3, :3]))
                for name in labels:
                    kinds[name][0] += 1
                    kinds[name][2].append(position[-1])
                    kinds[name][3].append(rotation[-1])
            if (seed - args.seed) % args.assembly_every == 0:
                verify_assembly(cell, mounting, rng, assembly)
        finally:
            cell.close()

    mm, deg = 1000.0, np.degrees(1.0)
    accuracy = 100.0 * identified / max(1, pieces_total)
    pos, rot = np.asarray(position) * mm, np.asarray(rotation) * deg
    print(f"\nperception benchmark: {args.scenes} scenes, {args.views} views each, seeds {args.seed}..")
    print(f"{'metric':44s} {'median':>9s} {'p95':>9s} {'target':>12s}")
    print(f"{'identification (pieces right / all)':44s} {accuracy:8.2f}% {'':>9s} {'100 %':>12s}"
          f"   ({identified}/{pieces_total})")
    if missed:
        print(f"{'  not identified (scene seed, piece)':44s} " + ", ".join(f"{s} {k} ({why})" for s, k, why in missed))
    for name, (right, total, kind_p, kind_r) in kinds.items():
        if total:
            errors = (f"   pose median {np.median(kind_p) * mm:.2f} mm {np.median(kind_r) * deg:.2f} deg"
                      if kind_p else "")
            print(f"{'  of them ' + name:44s} {100.0 * right / total:8.2f}%{'':22s}({right}/{total}){errors}")
    if touching_scenes:
        print(f"{'  scenes with two pieces in contact':44s} {touching_scenes:9d}")
    print(f"{'position error (mm)':44s} {np.median(pos):9.3f} {np.percentile(pos, 95):9.3f} {'<= 1 mm':>12s}")
    print(f"{'orientation error mod symmetry (deg)':44s} {np.median(rot):9.3f} {np.percentile(rot, 95):9.3f}"
          f" {'<= 2 deg':>12s}")
    print(f"{'hand-eye translation error (mm)':44s} {np.median(hand_eye_t) * mm:9.3f} "
          f"{np.percentile(hand_eye_t, 95) * mm:9.3f} {'<= 1 mm':>12s}")
    print(f"{'hand-eye rotation error (deg)':44s} {np.median(hand_eye_r) * deg:9.4f} "
          f"{np.percentile(hand_eye_r, 95) * deg:9.4f} {'<= 0.5 deg':>12s}")
    print(f"{'map RMS before registration (mm)':44s} {np.median(rms_before) * mm:9.3f} "
          f"{np.percentile(rms_before, 95) * mm:9.3f} {'':>12s}")
    print(f"{'map RMS after registration (mm)':44s} {np.median(rms_after) * mm:9.3f} "
          f"{np.percentile(rms_after, 95) * mm:9.3f} {'<= 1 mm':>12s}")
    print(f"{'detection ms per view, wall clock':44s} {np.median(detect_ms):9.1f} {np.percentile(detect_ms, 95):9.1f}"
          f" {'<= 50 ms':>12s}")
    print(f"{'  the same in CPU time of this process (ms)':44s} {np.median(detect_cpu_ms):9.1f} "
          f"{np.percentile(detect_cpu_ms, 95):9.1f} {'(aim <= 30)':>12s}")
    load_end = os.getloadavg()
    print(f"{'  load average (1, 5, 15 min) at start / end':44s} "
          f"{' '.join(f'{x:.1f}' for x in load_start)} / {' '.join(f'{x:.1f}' for x in load_end)}"
          f"  ({os.cpu_count()} CPUs: wall time on a shared machine grows with the load, CPU time much less)")
    print(f"{'map registration ms per view':44s} {np.median(register_ms):9.1f} "
          f"{np.percentile(register_ms, 95):9.1f} {'':>12s}")
    if assembly["cells"]:
        occupancy = 100.0 * assembly["cells_right"] / assembly["cells"]
        placed_p = np.asarray(assembly["placement_position"]) * mm
        placed_r = np.asarray(assembly["placement_rotation"]) * deg
        print(f"{'cell occupancy accuracy (partial assemblies)':44s} {occupancy:8.2f}% {'':>9s} {'100 %':>12s}"
              f"   ({assembly['cells_right']}/{assembly['cells']} cells, {len(placed_p)} assemblies)")
        print(f"{'placed piece position error vs plan (mm)':44s} {np.median(placed_p):9.3f} "
              f"{np.percentile(placed_p, 95):9.3f}")
        print(f"{'placed piece rotation error vs plan (deg)':44s} {np.median(placed_r):9.3f} "
              f"{np.percentile(placed_r, 95):9.3f}")
    print(f"identification {accuracy:.1f}%; pose median {np.median(pos):.2f} mm {np.median(rot):.2f} deg; "
          f"{np.median(detect_ms):.0f} ms per view")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
