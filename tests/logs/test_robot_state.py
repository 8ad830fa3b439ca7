"""The per-tick robot state call: joint states and /tf throttled to their own rates, the frames computed only
for the /tf messages written, and the batch queue preserving message order and content."""

from __future__ import annotations

from pathlib import Path

import pytest

from logs.reader import open_log
from logs.records import FrameSet
from logs.writer import open_run_log


def test_robot_state_throttles_each_channel_and_computes_only_written_frames(tmp_path: Path) -> None:
    path = tmp_path / "state.mcap"
    computed: list[float] = []

    def frames_at(t: float):  # noqa: ANN202
        def make() -> FrameSet:
            computed.append(t)
            return FrameSet(("base_link",), ("link_1",), [(t, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)])
        return make

    with open_run_log(path, "state", {"joint_states_hz": 50, "tf_hz": 20}) as log:
        for k in range(201):  # 2 s at 100 Hz
            t = k * 0.01
            log.log_robot_state(t, ("joint_1",), [t], frames_at(t))
    with open_log(path) as run:
        _names, times, rows = run.joint_states()
        tf = [(d.time, d.msg.transforms[0].transform.translation.x) for d in run.messages("/tf")]
    assert len(times) == 101 and rows[-1] == [pytest.approx(2.0)]  # 50 Hz
    assert len(tf) == 41 and all(x == pytest.approx(t) for t, x in tf)  # 20 Hz, the frames of their own time
    assert computed == pytest.approx([t for t, _ in tf])  # no frames computed for a /tf not written


def test_queue_is_written_when_it_grows_past_its_bound_whatever_the_period(tmp_path: Path) -> None:
    from logs.writer import MAX_PENDING

    path = tmp_path / "bound.mcap"
    log = open_run_log(path, "bound", {"flush_period": 1000.0})
    start = path.stat().st_size
    for k in range(MAX_PENDING + 10):
        log.log_console("INFO", f"line {k}", time_s=k * 1e-3)
    grown = path.stat().st_size
    log.finish()
    assert grown > start + 10_000  # written (compressed) before the period ran out
    with open_log(path) as run:
        assert run.count("/rosout") == MAX_PENDING + 10


def test_a_message_that_cannot_be_encoded_costs_only_itself(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    log = open_run_log(path, "bad", {"flush_period": 0.0})  # every write flushes: the error is the caller's
    log.log_joint_state(0.0, ("joint_1",), [0.1])
    with pytest.raises(ValueError, match="1 message\\(s\\) could not be encoded"):
        log.log_joint_state(0.1, ("joint_1",), ["not a number"])  # struct refuses it at the flush
    log.log_joint_state(0.2, ("joint_1",), [0.3])
    log.finish()
    with open_log(path) as run:
        assert [round(t, 3) for t in run.joint_states()[1]] == [0.0, 0.2]


def test_a_bad_message_at_the_end_still_leaves_a_finished_file(tmp_path: Path) -> None:
    path = tmp_path / "bad_end.mcap"
    log = open_run_log(path, "bad_end", {"flush_period": 1000.0})
    log.log_joint_state(0.0, ("joint_1",), [0.1])
    log.log_joint_state(0.1, ("joint_1",), ["not a number"])
    log.finish()
    with open_log(path) as run:
        errors = [d.msg.msg for d in run.messages("/rosout") if d.msg.level == 40]
        assert run.outcome[0] == "stopped" and run.count("/joint_states") == 1
    assert len(errors) == 1 and "could not be encoded" in errors[0]
