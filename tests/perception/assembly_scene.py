"""A 4-piece partial cube set into the simulator where the world model says it was placed, for the Verify tests.
Ground truth only sets the scene up."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scene_render import placed_cells, random_partial_assembly
from sim_harness import SimCell

from skills.nodes.geometry import assembly_point
from skills.nodes.observers import planned_pose
from skills.perception.piece_models import piece_model
from trees.wiring import build_run
from world_model.state import PlacedPiece

MISSION = Path(__file__).with_name("verify_only.yaml")


def build_assembly(move=None):
    """(run, plan, sim cell): a run of verify_only.yaml whose world model holds a 4-piece partial cube, each
    piece set into the simulator at its planned pose, or where `move(index, pose, table_z, size)` puts it."""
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
        if move is not None:
            pose = move(k, pose, targets, truth.table_z, size)
        sim.set_piece_pose(letter, pose)
        run.world.assembly.placed.append(PlacedPiece(letter, cells, 0.0))
    run.world.map.table_z = truth.table_z
    return run, plan, sim
