"""Properties of the logger: status at a time is the replay of the changes, throttles keep their rate,
config errors are clear; and the logger works as a real engine observer."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drivers.clock import SimClock
from logs.inspection import tree_at_text
from logs.reader import open_log
from logs.writer import LogConfig, LogConfigError, open_run_log
from trees.engine import BehaviorTree, Fallback, Scripted, Sequence
from trees.engine.events import StatusChange
from trees.engine.status import Status

STATUSES = list(Status)


@given(st.lists(st.tuples(st.floats(0.001, 1.0), st.integers(0, 4), st.sampled_from(STATUSES)), min_size=1,
                max_size=30),
       st.floats(0.0, 35.0))
def test_statuses_at_is_the_replay_of_changes_up_to_t(steps: list[tuple[float, int, Status]], at: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.mcap"
        t, current, expected = 0.0, {}, {}
        with open_run_log(path, "prop") as log:
            for dt, node, new in steps:
                t += dt
                log.on_status_change(StatusChange(node, f"root/n{node}", current.get(node, Status.IDLE), new, t))
                current[node] = new
                if t <= at:
                    expected[node] = new.value
        with open_log(path) as run:
            assert run.statuses_at(at) == expected


@given(st.lists(st.floats(0.0005, 0.2), min_size=2, max_size=200), st.sampled_from([10.0, 50.0, 100.0]))
def test_joint_state_throttle_keeps_the_rate(gaps: list[float], rate: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "j.mcap"
        times, t = [], 0.0
        with open_run_log(path, "prop", {"joint_states_hz": rate}) as log:
            for gap in gaps:
                t += gap
                times.append(t)
                log.log_joint_state(t, ["j"], [t])
        with open_log(path) as run:
            _names, written, rows = run.joint_states()
    period = 1.0 / rate
    assert written[0] == pytest.approx(times[0], abs=1e-9)
    assert all(b - a >= period * 0.999 - 1e-9 for a, b in zip(written, written[1:], strict=False))
    # Nothing is dropped that the rate allowed: after each written sample the next one written is the first
    # input at least one period later.
    assert rows[-1][0] == pytest.approx(written[-1])  # the position logged is the time it was given
    for a, b in zip(written, written[1:], strict=False):
        first_allowed = next(x for x in times if x - a >= period * 0.999)
        assert b == pytest.approx(first_allowed, abs=1e-6)


def test_config_errors_name_the_setting() -> None:
    with pytest.raises(LogConfigError, match="unknown log setting 'camera_rate'") as exc:
        LogConfig.from_mapping({"camera_rate": 2})
    assert exc.value.key == "camera_rate"
    with pytest.raises(LogConfigError, match="log.log_ticks is 'yes'"):
        LogConfig.from_mapping({"log_ticks": "yes"})
    with pytest.raises(ValueError, match="log.image_format is 'gif'"):
        LogConfig(image_format="gif")
    with pytest.raises(ValueError, match="log.camera_hz is -1"):
        LogConfig(camera_hz=-1)
    assert LogConfig.from_mapping({"camera_hz": 2, "path": "x.mcap"}).camera_hz == 2


def test_logger_as_an_engine_observer(record_tree) -> None:
    clock = SimClock()
    grasp = Scripted(name="grasp", statuses=["RUNNING", "FAILURE"])
    regrasp = Scripted(name="regrasp", statuses=["RUNNING", "SUCCESS"])
    tree = BehaviorTree(Sequence(Scripted(name="look", statuses=["SUCCESS"]), Fallback(grasp, regrasp,
                                 name="pick"), name="root"), clock=clock)
    path = record_tree("engine", tree, clock)
    with open_log(path) as run:
        assert run.outcome == ("success", "")
        nodes = run.tree_structure()
        assert [n.path for n in nodes] == [n.path for n in tree.structure()]
        assert {n.kind for n in nodes} == {"control", "action"}
        assert run.count("/soma/tree/tick") == tree.tick_count
        changes = [(c.path, c.new) for c in run.status_changes()]
        assert ("root/pick/grasp", "FAILURE") in changes and ("root/pick/regrasp", "SUCCESS") in changes
        drawn = tree_at_text(run, 0.1)
    # Drawn by the engine's renderer: at 0.1 s grasp has failed and the fallback runs regrasp.
    assert "✘ grasp" in drawn and "▶ regrasp" in drawn and "✔ look" in drawn
