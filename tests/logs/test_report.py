"""The report shows the whole run: at a glance (pieces, choosers, regrasps, failures), placements whose chooser
gave no Q-values, grasp and regrasp plans; failures and faults also reach the console channel."""

from __future__ import annotations

import math
import re
from pathlib import Path

from drivers.clock import SimClock
from logs.plots import plot_placements
from logs.reader import open_log
from logs.records import GraspPlanRecord, PlacedPiece, PlacementDecision, Pose, WorldSnapshot
from logs.report import report_html
from logs.writer import open_run_log
from world_model.failures import Failure, FailureCategory, FaultEvent

CELLS_V = ((0, 0, 0), (1, 0, 0), (0, 1, 0))


def _run_log(path: Path) -> Path:
    """A short run: two placements without Q-values (exact chooser), a grasp and a regrasp, a fault, a failure."""
    with open_run_log(path, "glance") as log:
        log.log_world(0.0, WorldSnapshot("cube", CELLS_V))
        log.log_placement(1.0, PlacementDecision("V", 3, (0, 0, 0), "exact", 12))
        log.log_grasp_plan(1.5, GraspPlanRecord("V", "regrasp", True, "flip onto the stand", Pose((0.3, 0.1, 0.02)),
                                                Pose((0.5, 0.0, 0.09)), 0.03))
        log.log_grasp_plan(4.0, GraspPlanRecord("V", "grasp", True, "top-down", Pose((0.5, 0.0, 0.09)),
                                                Pose((0.45, 0.0, 0.01)), 0.03))
        log.on_fault(FaultEvent(5.0, "grasp_slip", "gripper", {"at": "transport"}, "fingers opened 5 mm"))
        log.on_failure(Failure(5.5, FailureCategory.GRASP, "slip", "root/place", "object lost", "V"))
        log.log_placement(6.0, PlacementDecision("V", 3, (0, 0, 0), "dqn", 12, 0.75, 40, ((12, 0.75), (7, 0.5))))
        log.log_world(8.0, WorldSnapshot("cube", CELLS_V, (PlacedPiece("V", 3, CELLS_V),)))
        log.set_outcome("success")
    return path


def test_report_has_the_glance_the_plans_and_unrecorded_q_values(tmp_path: Path) -> None:
    with open_log(_run_log(tmp_path / "glance.mcap")) as log:
        html = report_html(log)
    assert "<h2>At a glance</h2>" in html
    assert "<td>pieces placed</td><td>1 (V); 3 of 3 cells filled</td>" in html
    assert "<td>placements chosen</td><td>2 (dqn 1, exact 1)</td>" in html
    assert "<td>grasp plans</td><td>2, of which 1 regrasps</td>" in html
    assert "<td>failures</td><td>1 (grasp 1)</td>" in html
    assert "<td>injected faults</td><td>1</td>" in html
    # The exact chooser's placement has no Q-value or mask: said so, not "nan" / 0.
    assert "<td>exact</td><td>not recorded</td><td>not recorded</td>" in html
    text = re.sub(r"data:image/png;base64,[^']+", "", html)  # base64 could hold any letters
    assert "<td>dqn</td><td>0.750</td><td>40</td>" in text and "nan" not in text
    assert "<td>regrasp</td><td>yes</td><td>30.0</td><td>(300, 100, 20)</td><td>(500, 0, 90)</td>" in html


def test_world_snapshots_come_back_in_order(tmp_path: Path) -> None:
    with open_log(_run_log(tmp_path / "w.mcap")) as log:
        snaps = log.world_snapshots()
    assert [t for t, _ in snaps] == [0.0, 8.0]
    assert [len(s.placed) for _, s in snaps] == [0, 1]


def test_placements_plot_without_q_values(tmp_path: Path) -> None:
    path = tmp_path / "only_exact.mcap"
    with open_run_log(path, "exact_only") as log:
        log.log_placement(1.0, PlacementDecision("V", 3, (0, 0, 0), "exact", 12))
    with open_log(path) as run:
        assert all(math.isnan(d.q_value) for _, d in run.placements())
        png = plot_placements(run, tmp_path / "p.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_failures_and_faults_reach_the_console_channel(tmp_path: Path) -> None:
    with open_log(_run_log(tmp_path / "c.mcap")) as log:
        lines = [(d.msg.level, d.msg.name, d.msg.msg) for d in log.messages("/rosout")]
    assert (30, "soma.faults", "fault injected: grasp_slip on gripper (fingers opened 5 mm)") in lines
    assert (30, "soma.failures", "grasp/slip at root/place: object lost") in lines


def test_python_logging_is_captured_until_the_file_is_finished(tmp_path: Path) -> None:
    import logging

    path = tmp_path / "py.mcap"
    soma = logging.getLogger("soma")
    before = (list(soma.handlers), soma.level)
    with open_run_log(path, "py") as log:
        log.capture_logging("soma")
        logging.getLogger("soma.skills").info("regrasp needed for %s", "V")
    logging.getLogger("soma.skills").info("after the end")  # the handler is gone: nothing, no error
    assert (list(soma.handlers), soma.level) == before
    with open_log(path) as run:
        lines = [(d.msg.level, d.msg.name, d.msg.msg) for d in run.messages("/rosout")]
    assert lines == [(20, "soma.skills", "regrasp needed for V")]


def test_gantt_counts_instant_leaves_that_repeat_their_result(record_tree) -> None:
    """A leaf that succeeds within one tick every cycle changes status only the first time; the Gantt's
    activities still hold one run per cycle (inferred from the Sequence around it), and nothing more."""
    from logs.plots import leaf_activities, unlogged_runs
    from trees.engine import BehaviorTree, Fallback, Scripted, Sequence
    from trees.engine.decorators import Repeat

    clock = SimClock()
    cycle = Sequence(Scripted(name="choose", statuses=["SUCCESS"]),
                     Fallback(Scripted(name="fast", statuses=["SUCCESS"]), Scripted(name="slow", statuses=["SUCCESS"]),
                              name="plan"),
                     Scripted(name="move", statuses=["RUNNING", "SUCCESS"], after="repeat"), name="cycle")
    tree = BehaviorTree(Repeat(cycle, name="root", num_cycles=3), clock=clock)
    path = record_tree("cycles", tree, clock)
    with open_log(path) as run:
        nodes, changes = run.tree_structure(), run.status_changes()
        acts = leaf_activities(nodes, changes, run.duration) + unlogged_runs(nodes, changes, run.duration)
    runs = {name: sorted(round(a.start, 3) for a in acts if a.path.endswith("/" + name))
            for name in ("choose", "fast", "slow", "move")}
    assert runs["move"] == [0.0, 0.2, 0.4]  # RUNNING changes: logged
    assert runs["choose"] == [0.0, 0.2, 0.4] and runs["fast"] == [0.0, 0.2, 0.4]  # 2 of each inferred
    assert runs["slow"] == []  # never ticked: the Fallback's first child succeeds
    assert all(a.result == "SUCCESS" for a in acts if not a.path.endswith("/move"))
