"""The inspection texts: summary, timeline filters, tree and world at a time, the failure taxonomy table."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from logs.inspection import (
    assembly_layers,
    failure_table,
    failure_table_text,
    info_text,
    matches_node,
    timeline,
    tree_at_text,
    wilson_interval,
    world_at_text,
)
from logs.reader import open_log
from logs.records import WorldSnapshot
from logs.sample_run import CUBE_CELLS, CUBE_SOLUTION
from logs.writer import open_run_log
from world_model.failures import Failure, FailureCategory


def test_info_lists_mission_outcome_channels_and_failures(sample_log: Path) -> None:
    with open_log(sample_log) as log:
        text = info_text(log)
    assert "mission   sample_assembly" in text
    assert "outcome   success" in text
    assert "/joint_states" in text and "sensor_msgs/msg/JointState" in text
    assert "failures  1: grasp/slip 1" in text
    assert "50.0" in next(line for line in text.splitlines() if "/joint_states" in line)


def test_timeline_filters_by_node_and_window(sample_log: Path) -> None:
    with open_log(sample_log) as log:
        everything = timeline(log)
        only_l = timeline(log, "piece_L")
        window = timeline(log, None, 5.0, 10.0)
    assert [r.time for r in everything] == sorted(r.time for r in everything)
    assert only_l and all("/piece_L" in r.path for r in only_l)
    assert any(r.path.endswith("piece_L/place") and r.new == "FAILURE" for r in only_l)  # the slip
    assert window and all(5.0 <= r.time <= 10.0 for r in window)
    assert len(window) < len(everything)


def test_tree_at_shows_statuses_of_that_moment(sample_log: Path) -> None:
    with open_log(sample_log) as log:
        early = tree_at_text(log, 0.0, unicode=False)
        later = tree_at_text(log, 12.0, unicode=False)
    assert "> perceive (Perceive)" in early.splitlines()[3]  # root, piece_V, then its first skill running
    assert "+ piece_V (Sequence)" in later


def test_world_at_draws_the_layers_of_placed_pieces(sample_log: Path) -> None:
    with open_log(sample_log) as log:
        text = world_at_text(log, 29.0)
        none = world_at_text(log, -1.0)
    assert "placed: V, L" in text and "z=0" in text
    assert "no world-model snapshot" in none


def test_assembly_layers_puts_each_letter_in_its_cells() -> None:
    text = assembly_layers(WorldSnapshot("cube", CUBE_CELLS, CUBE_SOLUTION[:2]))
    rows = text.splitlines()
    assert rows[0].split() == ["z=0", "z=1", "z=2"]
    # y = 2 is the first grid row: L fills (0..2, 2, 0) and (0, 2, 1).
    assert rows[1].split()[:3] == ["L", "L", "L"] and rows[1].split()[3] == "L"
    # V is at (1,1,0), (2,0,0), (2,1,0).
    assert rows[2].split()[:3] == [".", "V", "V"]
    assert rows[3].split()[:3] == [".", ".", "V"]
    assert text.count("V") == 3 and text.count("L") == 4


@given(st.lists(st.text(alphabet="abc", min_size=1, max_size=3), min_size=1, max_size=4),
       st.integers(min_value=0, max_value=3))
def test_matches_node_selects_the_node_and_its_subtree(parts: list[str], cut: int) -> None:
    path = "/".join(parts)
    prefix = "/".join(parts[: max(1, min(cut, len(parts)))])
    assert matches_node(path, path)
    assert matches_node(path, prefix)
    assert matches_node(path, parts[-1])
    assert not matches_node(path, path + "x")


def _run(path: Path, outcome: str, failures: list[Failure]) -> Path:
    with open_run_log(path, "t") as log:
        for f in failures:
            log.on_failure(f)
        log.set_outcome(outcome)
    return path


def test_failure_table_over_many_runs(tmp_path: Path) -> None:
    slip = Failure(1.0, FailureCategory.GRASP, "slip", "place", "slipped")
    no_ik = Failure(2.0, FailureCategory.PLANNING, "no_ik", "plan_grasp", "unreachable")
    paths = [
        _run(tmp_path / "a.mcap", "success", [slip]),
        _run(tmp_path / "b.mcap", "failure", [slip, no_ik]),
        _run(tmp_path / "c.mcap", "failure", [slip]),
        _run(tmp_path / "d.mcap", "success", []),
    ]
    (tmp_path / "junk.mcap").write_text("not mcap")
    table = failure_table([*paths, tmp_path / "junk.mcap"])
    assert table.runs == 4 and table.successes == 2
    assert table.ending == {"planning/no_ik": 1, "grasp/slip": 1}
    assert table.events == {("grasp", "slip"): 3, ("planning", "no_ik"): 1}
    assert table.runs_with[("grasp", "slip")] == 3
    assert len(table.skipped) == 1 and "not an MCAP file" in table.skipped[0]
    text = failure_table_text(table)
    assert "success" in text and "50.0%" in text
    assert "grasp        slip" in text and "75.0%" in text


def test_wilson_interval_is_sane_at_the_edges() -> None:
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and 0.25 < hi < 0.35  # Wald would give [0, 0]
    lo, hi = wilson_interval(225, 300)
    assert 0.69 < lo < 0.71 and 0.79 < hi < 0.80
