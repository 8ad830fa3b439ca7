"""The Verify skill on the camera checks the whole assembly: a piece placed earlier and knocked out of its
cells after its own check is reported `misplaced` with its letter, while the pieces still in place are not.
Ground truth only sets the scene up."""

from pathlib import Path

import numpy as np
import pytest
from scene_render import placed_cells, random_partial_assembly
from sim_harness import SimCell

from skills.nodes.geometry import assembly_point
from skills.nodes.observers import planned_pose
from skills.perception.piece_models import piece_model
from skills.perception.rigid import make_transform
from trees.wiring import build_run, execute
from world_model.state import PlacedPiece

MISSION = Path(__file__).with_name("verify_only.yaml")


def build_assembly(knocked: int | None):
    """A run whose world model holds a 4-piece partial cube, set into the simulator where planned, except the
    piece `knocked` (an index; nothing rests on the third one), which lies on the table 20 cm away."""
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
        if k == knocked:
            pose = make_transform(pose[:3, :3], [0.30, 0.12, pose[2, 3] - targets[:, 2].min() + truth.table_z + size / 2])
        sim.set_piece_pose(letter, pose)
        run.world.assembly.placed.append(PlacedPiece(letter, cells, 0.0))
    run.world.map.table_z = truth.table_z
    return run, plan


@pytest.mark.parametrize("knocked", [None, 2])
def test_verify_reports_an_earlier_piece_knocked_out_of_the_assembly(knocked):
    run, plan = build_assembly(knocked)
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    if knocked is None:
        assert report.success, [f.message for f in misplaced]
        return
    assert not report.success
    assert [(f.kind, f.piece) for f in misplaced] == [("misaligned", plan[knocked][0])]
    assert "placed earlier" in misplaced[0].message and "see through" in misplaced[0].message
    assert run.world.failures.pending is misplaced[0]
