"""End to end on the simulator (short): the assembly mission loads, places pieces, and reports honestly."""

from __future__ import annotations

from pathlib import Path

from trees.wiring import build_run, execute

MISSIONS = Path(__file__).resolve().parents[2] / "trees" / "missions"


def test_an_infeasible_target_ends_with_a_sequence_failure_not_a_hang():
    # With flips on the stand every random layout of the cube can be built; a figure without a solution cannot.
    slab = Path(__file__).with_name("slab.yaml")
    run = build_run(MISSIONS / "assemble_cube.yaml", seed=0, overrides={"log_path": None, "figure": str(slab)})
    report = execute(run, max_ticks=2000)
    assert not report.success and report.stopped_by == "finished"
    assert report.failures["sequence"] >= 1
    assert report.remedies[-1][2] == "give_up"
