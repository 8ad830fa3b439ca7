"""Verify records where the piece it checked really is (its mean in-plane offset from the plan), so that the next
insertions keep clear of it. Ground truth only sets the scene up."""

import numpy as np
from assembly_scene import build_assembly

from skills.nodes.geometry import planned_centres
from trees.wiring import execute

OFFSET = np.array([0.0022, -0.0012])  # m: the last piece rests this far off its planned place


def test_verify_measures_the_last_pieces_offset():
    def move(k, pose, targets, table_z, size):
        if k == 3:
            pose = pose.copy()
            pose[:2, 3] += OFFSET
        return pose

    run, plan, sim = build_assembly(move)
    cell = run.cell
    report = execute(run)
    assert report.success
    placed = run.world.assembly.placed
    last = placed[-1]
    true_offset = (sim.piece_poses()[last.letter][:3, 3] - planned_centres(cell.layout, last.cells).mean(axis=0))[:2]
    assert np.linalg.norm(true_offset - OFFSET) < 0.0015  # the piece settled near where it was put
    assert np.linalg.norm(np.array(last.measured_offset) - true_offset) < 0.0006
    assert all(p.measured_offset == (0.0, 0.0) for p in placed[:-1])  # only the piece checked is measured
