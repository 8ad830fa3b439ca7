"""Verify records where the piece it checked really is (its mean in-plane offset from the plan), so that the next
insertions keep clear of it. Ground truth only sets the scene up."""

from pathlib import Path

import numpy as np
from scene_render import placed_cells, random_partial_assembly
from sim_harness import SimCell

from skills.nodes.geometry import assembly_point, planned_centres
from skills.nodes.observers import planned_pose
from skills.perception.piece_models import piece_model
from trees.wiring import build_run, execute
from world_model.state import PlacedPiece

MISSION = Path(__file__).with_name("verify_only.yaml")
OFFSET = np.array([0.0022, -0.0012])  # m: the last piece rests this far off its planned place


def test_verify_measures_the_last_pieces_offset():
    run = build_run(MISSION, overrides={"log_path": None})
    truth = run.backend.ground_truth()
    run.backend.camera._mounting = truth.camera_mounting.copy()  # skip the calibration (its own test)
    cell, sim = run.cell, SimCell(run.backend, run.cell.kin())
    plan = random_partial_assembly(np.random.default_rng(2), 4)
    for k, (letter, orientation, anchor) in enumerate(plan):
        cells = tuple(sorted(placed_cells(letter, orientation, anchor)))
        size = truth.domain.pieces[letter].cube_size
        model = piece_model(letter)
        targets = np.array([assembly_point(cell.layout, c, truth.table_z) for c in cells])
        pose = planned_pose(model.cell_centers() * size / model.cube_size, targets)
        if k == len(plan) - 1:
            pose[:2, 3] += OFFSET
        sim.set_piece_pose(letter, pose)
        run.world.assembly.placed.append(PlacedPiece(letter, cells, 0.0))
    run.world.map.table_z = truth.table_z
    report = execute(run)
    assert report.success
    placed = run.world.assembly.placed
    last = placed[-1]
    true_offset = (sim.piece_poses()[last.letter][:3, 3] - planned_centres(cell.layout, last.cells).mean(axis=0))[:2]
    assert np.linalg.norm(true_offset - OFFSET) < 0.0015  # the piece settled near where it was put
    assert np.linalg.norm(np.array(last.measured_offset) - true_offset) < 0.0006
    assert all(p.measured_offset == (0.0, 0.0) for p in placed[:-1])  # only the piece checked is measured
