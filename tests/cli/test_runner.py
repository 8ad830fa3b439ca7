"""The runner: rate, clocks, before_tick hooks, budgets, Ctrl-C, and the console printer/summary."""

import io
import time
from pathlib import Path

import pytest

from drivers.clock import SimClock, WallClock
from trees.console import ConsolePrinter, format_summary
from trees.engine import AlwaysRunning, BehaviorTree, Delay, Scripted, Sequence, StatefulAction, Status
from trees.mission import load_mission
from trees.runner import run

DEMO = Path(__file__).resolve().parents[2] / "trees/missions/demo.yaml"


def test_sim_clock_advances_one_period_per_tick():
    clock = SimClock()
    tree = BehaviorTree(Sequence(Delay(Scripted(statuses=["SUCCESS"]), seconds=1.0)))
    dts = []
    result = run(tree, clock, 20.0, before_tick=[dts.append])
    assert result.status is Status.SUCCESS and result.stopped_by == "finished" and result.exit_code == 0
    assert result.ticks == 21 and result.sim_time == pytest.approx(1.0)
    assert dts == [pytest.approx(0.05)] * 20  # before every tick but the first


def test_a_hook_that_advances_the_sim_clock_is_not_doubled():
    clock = SimClock()
    tree = BehaviorTree(Delay(Scripted(statuses=["SUCCESS"]), seconds=1.0))
    result = run(tree, clock, 10.0, before_tick=[clock.advance])  # as the simulator's step(dt) does
    assert result.ticks == 11 and clock.now() == pytest.approx(1.0)


def test_max_ticks_halts_the_tree():
    leaf = AlwaysRunning()
    tree = BehaviorTree(Sequence(leaf))
    result = run(tree, SimClock(), 10.0, max_ticks=5)
    assert (result.stopped_by, result.ticks, result.status, result.exit_code) == ("max_ticks", 5, Status.RUNNING, 1)
    assert leaf.status is Status.IDLE and tree.status is Status.IDLE


def test_timeout_in_clock_time():
    result = run(BehaviorTree(AlwaysRunning()), SimClock(), 10.0, timeout_s=2.0)
    assert result.stopped_by == "timeout" and result.ticks == 20


class Motion(StatefulAction):
    def on_start(self):
        self.halted = False
        return Status.RUNNING

    def on_running(self):
        return Status.RUNNING

    def on_halted(self):
        self.halted = True


def test_ctrl_c_halts_cleanly():
    motion = Motion()
    tree = BehaviorTree(Sequence(motion))
    calls = []

    def hook(dt):
        calls.append(dt)
        if len(calls) == 3:
            raise KeyboardInterrupt

    result = run(tree, SimClock(), 10.0, before_tick=[hook])
    assert (result.stopped_by, result.exit_code, result.ticks) == ("interrupted", 130, 3)
    assert motion.halted and tree.status is Status.IDLE


def test_wall_clock_sleeps_until_each_period():
    slept = []

    def sleep(seconds):
        slept.append(seconds)
        time.sleep(seconds)

    result = run(BehaviorTree(AlwaysRunning()), WallClock(), 100.0, max_ticks=4, sleep=sleep)
    assert result.ticks == 4 and len(slept) + result.overruns == 3
    assert all(0 < s <= 0.01 for s in slept)
    assert result.wall_time >= 0.03 - 0.002 * result.overruns


def test_mission_supplies_rate_clock_and_observers_are_detached():
    mission = load_mission(DEMO)
    printer = ConsolePrinter(mission.tree, io.StringIO(), mode="changes")
    result = run(mission, observers=[printer])
    assert result.succeeded and result.sim_time == pytest.approx((result.ticks - 1) / 20)
    assert mission.tree.observers == ()
    lines = printer.stream.getvalue().splitlines()
    assert len(lines) == printer.change_count > 0
    assert "t=   0.000  demo/look/perceive  IDLE -> RUNNING" in lines
    summary = format_summary(result, mission.tree, printer.change_count)
    assert summary.startswith(f"demo: SUCCESS (finished) after {result.ticks} ticks, 2.20 s clock time")


def test_tree_printer_throttles_and_draws_ascii():
    mission = load_mission(DEMO)
    stream = io.StringIO()
    printer = ConsolePrinter(mission.tree, stream, mode="tree", interval_s=3600.0, unicode=False, color=False)
    run(mission, observers=[printer])
    assert printer.frames == 1  # the first frame, then nothing within the interval
    assert stream.getvalue().isascii() and "> demo (Sequence)" in stream.getvalue()


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_tree_printer_redraws_in_place_on_a_terminal():
    mission = load_mission(DEMO)
    stream = FakeTerminal()
    printer = ConsolePrinter(mission.tree, stream, mode="tree", interval_s=0.0)
    run(mission, observers=[printer])
    text = stream.getvalue()
    frame_lines = len(mission.tree) + 1
    assert printer.frames > 2 and printer.color
    assert text.count(f"\033[{frame_lines}F\033[J") == printer.frames - 1
    assert "\033[32m" in text  # SUCCESS in green
