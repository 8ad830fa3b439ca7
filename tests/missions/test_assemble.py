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


def test_the_cube_mission_runs_the_robot_checkpoint_named_relative_to_its_file():
    from pathlib import Path

    from trees.wiring import build_run

    run = build_run("trees/missions/assemble_cube.yaml", seed=0)
    path = Path(run.cell.policy_path)
    assert path.name == "dqn_agent_robot.pt" and path.exists()
    assert run.cell.placement_policy() is not None
    run.backend.close()
