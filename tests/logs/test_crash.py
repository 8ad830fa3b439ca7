"""Crash behaviour: SIGKILL loses at most the last second (after `recover`), Ctrl-C and exceptions finish the
file, and the background flush covers quiet spells."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from logs.reader import LogFileError, open_log
from logs.recover import recover
from logs.writer import open_run_log
from trees.engine.events import StatusChange
from trees.engine.status import Status

REPO = Path(__file__).resolve().parents[2]

# A run paced by the wall clock (as on the real cell): joint states at 100 Hz and a status change every 0.1 s.
# It prints the clock time of every message after writing it, so the test knows what was logged.
CHILD = r"""
import sys, time
from logs.writer import open_run_log
from trees.engine.events import StatusChange
from trees.engine.status import Status
t0 = time.monotonic()
with open_run_log(sys.argv[1], "crash_test", {"joint_states_hz": 100}) as log:
    i = 0
    while True:
        t = time.monotonic() - t0
        log.log_joint_state(t, ["joint_1"], [t])
        if i % 10 == 0:
            log.on_status_change(StatusChange(1, "root/a", Status.IDLE, Status.RUNNING, t))
        print(f"{t:.4f}", flush=True)
        i += 1
        time.sleep(0.01)
"""


def _start(path: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    # The child gets Ctrl-C's default handling even when the test runner was started with SIGINT ignored (a
    # background job of a non-interactive shell): Python then installs no KeyboardInterrupt and the test hung.
    return subprocess.Popen([sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True, env=env,
                            cwd=REPO, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def _run_until(proc: subprocess.Popen[str], seconds: float) -> list[float]:
    # The clock times the child reported written, up to the first at or past `seconds`.
    assert proc.stdout is not None
    written: list[float] = []
    for line in proc.stdout:
        written.append(float(line))
        if written[-1] >= seconds:
            break
    return written


def _assert_kept(kept_times: list[float], written: list[float]) -> None:
    # Nothing is missing: every sample written is there, or one less than the 100 Hz throttle's 0.01 s before
    # it. Not a bound on the gaps: at load 6-8 the loop itself pauses for more than 0.05 s, and that failed a
    # full-suite run.
    kept = np.asarray(kept_times)
    for t in written:
        before = int(np.searchsorted(kept, t + 1e-4)) - 1  # the last kept sample at or before t
        assert before >= 0 and t - kept[before] <= 0.0101, (t, kept[max(before, 0)])


def test_sigkill_then_recover_keeps_all_but_the_last_second(tmp_path: Path) -> None:
    broken, fixed = tmp_path / "killed.mcap", tmp_path / "fixed.mcap"
    proc = _start(broken)
    written = _run_until(proc, 2.5)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert proc.stdout is not None
    written += [float(line) for line in proc.stdout]  # printed between our read and the kill: written too
    last_written = max(written)
    with pytest.raises(LogFileError, match="truncated"):
        open_log(broken)
    result = recover(broken, fixed)
    with open_log(fixed) as log:
        assert log.outcome[0] == "unfinished"
        _names, times, _rows = log.joint_states()
        # The first sample kept is the first written, whenever the loaded machine let the child write it (a
        # bound on its clock time, 0.25 s, failed at nice 19 and load 7: 0.35 s).
        assert times == sorted(times) and times[0] == pytest.approx(written[0], abs=1e-4)
        assert times[-1] >= last_written - 1.0
        _assert_kept(times, [t for t in written if t <= last_written - 1.0])
        assert log.status_changes()[-1].time >= last_written - 1.0
    with AnyReader([fixed]) as reader:  # the salvaged file is whole for an independent reader too
        assert result.messages == sum(1 for _ in reader.messages())


def test_ctrl_c_leaves_a_finished_file(tmp_path: Path) -> None:
    path = tmp_path / "interrupted.mcap"
    proc = _start(path)
    written = _run_until(proc, 0.5)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=10)
    assert proc.returncode != 0
    with open_log(path) as log:
        assert log.outcome == ("interrupted", "Ctrl-C")
        # Every sample the child wrote before the interrupt is in the file (a count, > 20 in 0.5 s, failed at
        # nice 19 and load 7: the starved loop wrote 1 and 13).
        _assert_kept(log.joint_states()[1], written)


def test_exception_in_the_run_finishes_the_file_with_the_error(tmp_path: Path) -> None:
    path = tmp_path / "error.mcap"
    with pytest.raises(RuntimeError), open_run_log(path, "boom") as log:
        log.on_status_change(StatusChange(0, "root", Status.IDLE, Status.RUNNING, 0.1))
        raise RuntimeError("driver exploded")
    with open_log(path) as run:
        assert run.outcome == ("error", "RuntimeError: driver exploded")
        assert len(run.status_changes()) == 1


def test_background_flush_saves_messages_written_before_a_quiet_spell(tmp_path: Path) -> None:
    path, snapshot, fixed = tmp_path / "quiet.mcap", tmp_path / "copy.mcap", tmp_path / "fixed.mcap"
    log = open_run_log(path, "quiet", {"flush_period": 0.2})
    log.on_status_change(StatusChange(0, "root", Status.IDLE, Status.RUNNING, 0.01))
    time.sleep(0.6)  # no more writes: only the timer can flush
    shutil.copyfile(path, snapshot)  # what a SIGKILL now would leave on disk
    log.finish()
    recover(snapshot, fixed)
    with open_log(fixed) as run:
        assert [r.path for r in run.status_changes()] == ["root"]


def test_recover_rejects_non_mcap_and_same_output(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello world")
    with pytest.raises(LogFileError, match="not an MCAP file"):
        recover(junk, tmp_path / "out.mcap")
    with pytest.raises(LogFileError, match="different file"):
        recover(junk, junk)
    with pytest.raises(LogFileError, match="no such file"):
        recover(tmp_path / "missing.mcap", tmp_path / "out.mcap")


def test_a_log_never_closed_is_finished_at_interpreter_exit(tmp_path: Path) -> None:
    path = tmp_path / "forgot.mcap"
    code = ("import sys; from logs.writer import open_run_log; log = open_run_log(sys.argv[1], 'forgot'); "
            "log.log_console('INFO', 'bye', time_s=0.5)")
    subprocess.run([sys.executable, "-c", code, str(path)], check=True, cwd=REPO,
                   env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=60)
    with open_log(path) as run:
        assert run.outcome == ("stopped", "the process exited without closing the log")
        assert run.count("/rosout") == 1
