"""Decorators and built-in leaves: ticks, statuses, halts, clock-driven timing, one attempt per tick."""

import pytest

from drivers.clock import SimClock
from trees.engine import (
    AlwaysFailure,
    AlwaysRunning,
    AlwaysSuccess,
    Delay,
    ForceFailure,
    ForceSuccess,
    Inverter,
    KeepRunningUntilFailure,
    NodeConfigError,
    Precondition,
    ReactiveSequence,
    Repeat,
    Retry,
    RunOnce,
    Scripted,
    Sequence,
    Status,
    SubTree,
    Timeout,
)

R, S, F, IDLE = Status.RUNNING, Status.SUCCESS, Status.FAILURE, Status.IDLE


def sc(name, *statuses, after="hold"):
    return Scripted(name, statuses=list(statuses), after=after)


def ticks(tree, n, clock=None, dt=0.1):
    out = []
    for _ in range(n):
        out.append(tree.tick())
        if clock is not None:
            clock.advance(dt)
    return out


@pytest.mark.parametrize(
    ("cls", "expected"),
    [(Inverter, [R, F, S]), (ForceSuccess, [R, S, S]), (ForceFailure, [R, F, F])],
)
def test_result_mapping_decorators(make_tree, cls, expected):
    child = sc("c", "RUNNING", "SUCCESS", "FAILURE")
    tree = make_tree(cls(child))
    assert ticks(tree, 3) == expected


def test_inverter_halt_passes_to_child(make_tree):
    child = sc("c", "RUNNING")
    tree = make_tree(Inverter(child))
    tree.tick()
    tree.halt()
    assert child.halt_count == 1 and tree.status is IDLE


class TestRetry:
    def test_one_attempt_per_tick_with_running_between(self, make_tree):
        child = sc("c", "FAILURE", "FAILURE", "SUCCESS")
        tree = make_tree(Retry(child, num_attempts=3))
        assert ticks(tree, 3) == [R, R, S]
        assert child.tick_count == 3

    def test_gives_up_after_n_attempts(self, make_tree):
        child = sc("c", "FAILURE")
        tree = make_tree(Retry(child, num_attempts=2))
        assert ticks(tree, 2) == [R, F]
        assert ticks(tree, 2) == [R, F]  # the count starts again after giving up

    def test_unlimited(self, make_tree):
        tree = make_tree(Retry(sc("c", "FAILURE"), num_attempts=-1))
        assert set(ticks(tree, 50)) == {R}

    def test_halt_resets_attempts(self, make_tree):
        child = sc("c", "FAILURE")
        node = Retry(child, num_attempts=2)
        tree = make_tree(node)
        tree.tick()
        tree.halt()
        assert node.attempts == 0 and tree.status is IDLE
        assert ticks(tree, 2) == [R, F]

    def test_bad_count(self):
        with pytest.raises(NodeConfigError):
            Retry(AlwaysSuccess(), num_attempts=0)


class TestRepeat:
    def test_cycles_one_per_tick(self, make_tree):
        child = sc("c", "SUCCESS")
        tree = make_tree(Repeat(child, num_cycles=3))
        assert ticks(tree, 3) == [R, R, S]
        assert child.tick_count == 3

    def test_failure_stops(self, make_tree):
        tree = make_tree(Repeat(sc("c", "SUCCESS", "FAILURE"), num_cycles=5))
        assert ticks(tree, 2) == [R, F]

    def test_running_child_passes_through(self, make_tree):
        tree = make_tree(Repeat(sc("c", "RUNNING", "SUCCESS"), num_cycles=2))
        assert ticks(tree, 3) == [R, R, S]


class TestTimeout:
    def test_fails_and_halts_child_after_deadline(self, make_tree):
        clock = SimClock()
        child = sc("c", "RUNNING")
        tree = make_tree(Timeout(child, seconds=0.3), clock=clock)
        assert ticks(tree, 4, clock) == [R, R, R, F]
        assert child.halt_count == 1 and child.tick_count == 3

    def test_child_finishing_in_time(self, make_tree):
        clock = SimClock()
        tree = make_tree(Timeout(sc("c", "RUNNING", "SUCCESS"), seconds=1.0), clock=clock)
        assert ticks(tree, 2, clock) == [R, S]

    def test_timer_restarts_for_the_next_run(self, make_tree):
        clock = SimClock()
        child = sc("c", "RUNNING", "SUCCESS", "RUNNING", "RUNNING", "SUCCESS")
        tree = make_tree(Timeout(child, seconds=0.5), clock=clock)
        assert ticks(tree, 5, clock) == [R, S, R, R, S]


class TestDelay:
    def test_waits_on_the_clock_then_ticks_child(self, make_tree):
        clock = SimClock()
        child = sc("c", "SUCCESS")
        tree = make_tree(Delay(child, seconds=0.5), clock=clock)
        assert ticks(tree, 6, clock) == [R, R, R, R, R, S]
        assert child.tick_count == 1

    def test_halt_restarts_the_wait(self, make_tree):
        clock = SimClock()
        child = sc("c", "SUCCESS")
        tree = make_tree(Delay(child, seconds=0.2), clock=clock)
        ticks(tree, 2, clock)
        tree.halt()
        assert ticks(tree, 3, clock) == [R, R, S]

    def test_zero_delay(self, make_tree):
        tree = make_tree(Delay(AlwaysSuccess(), seconds=0))
        assert tree.tick() is S


class TestRunOnce:
    def test_runs_child_once_then_replays_result(self, make_tree):
        child = sc("c", "RUNNING", "FAILURE", "SUCCESS")
        tree = make_tree(RunOnce(child))
        assert ticks(tree, 4) == [R, F, F, F]
        assert child.tick_count == 2

    def test_reset_allows_another_run(self, make_tree):
        child = sc("c", "SUCCESS")
        tree = make_tree(RunOnce(child))
        tree.tick()
        tree.reset()
        tree.tick()
        assert child.tick_count == 2


def test_keep_running_until_failure(make_tree):
    child = sc("c", "SUCCESS", "RUNNING", "SUCCESS", "FAILURE")
    tree = make_tree(KeepRunningUntilFailure(child))
    assert ticks(tree, 4) == [R, R, R, F]


class TestPrecondition:
    def test_checks_entry_before_starting(self, make_tree):
        child = sc("c", "RUNNING", "SUCCESS")
        tree = make_tree(Precondition(child, equals="go", remap={"value": "command"}))
        assert tree.tick() is F and child.tick_count == 0  # entry missing counts as not equal
        tree.blackboard["command"] = "go"
        assert tree.tick() is R
        tree.blackboard["command"] = "stop"
        assert tree.tick() is S  # not re-checked while the child runs
        assert tree.tick() is F

    def test_else_status(self, make_tree):
        tree = make_tree(Precondition(AlwaysSuccess(), equals=1, else_status="SUCCESS"))
        tree.blackboard["value"] = 2
        assert tree.tick() is S


class TestLeaves:
    def test_constant_leaves(self, make_tree):
        assert make_tree(AlwaysSuccess()).tick() is S
        assert make_tree(AlwaysFailure()).tick() is F
        assert make_tree(AlwaysRunning()).tick() is R

    def test_scripted_holds_or_repeats(self, make_tree):
        hold = make_tree(sc("h", "RUNNING", "SUCCESS"))
        assert ticks(hold, 4) == [R, S, S, S]
        rep = make_tree(sc("r", "FAILURE", "SUCCESS", after="repeat"))
        assert ticks(rep, 4) == [F, S, F, S]

    def test_scripted_records_tick_and_halt_times(self, make_tree):
        clock = SimClock()
        leaf = sc("c", "RUNNING")
        tree = make_tree(Sequence(leaf), clock=clock)
        ticks(tree, 3, clock, dt=0.5)
        tree.halt()
        assert leaf.tick_times == [0.0, 0.5, 1.0]
        assert leaf.halt_times == [1.5]

    def test_scripted_writes_on_success(self, make_tree):
        leaf = Scripted("w", statuses=["RUNNING", "SUCCESS"], writes={"pose": [1, 2]}, remap={"pose": "goal"})
        tree = make_tree(leaf)
        tree.tick()
        assert "goal" not in tree.blackboard
        tree.tick()
        assert tree.blackboard["goal"] == [1, 2]

    @pytest.mark.parametrize("bad", [[], ["DONE"], "SUCCESS", [1]])
    def test_scripted_rejects_bad_statuses(self, bad):
        with pytest.raises(NodeConfigError):
            Scripted(statuses=bad)

    def test_halting_finished_node_is_noop(self, make_tree):
        leaf = sc("c", "SUCCESS")
        tree = make_tree(ReactiveSequence(leaf))
        tree.tick()
        tree.halt()
        assert leaf.status is S and leaf.halt_count == 0


@pytest.mark.parametrize(
    "build",
    [
        lambda c: Inverter(c),
        lambda c: ForceSuccess(c),
        lambda c: ForceFailure(c),
        lambda c: Retry(c, num_attempts=3),
        lambda c: Repeat(c, num_cycles=3),
        lambda c: Timeout(c, seconds=10.0),
        lambda c: Delay(c, seconds=0.0),
        lambda c: RunOnce(c),
        lambda c: KeepRunningUntilFailure(c),
        lambda c: Precondition(c, equals=1),
        lambda c: SubTree(c),
    ],
    ids=["Inverter", "ForceSuccess", "ForceFailure", "Retry", "Repeat", "Timeout", "Delay", "RunOnce",
         "KeepRunningUntilFailure", "Precondition", "SubTree"],
)
def test_every_decorator_halts_its_running_child_once_and_restarts(make_tree, build):
    child = sc("c", "RUNNING")
    tree = make_tree(build(child))
    tree.blackboard["value"] = 1
    assert tree.tick() is R and child.status is R
    tree.halt()
    assert (tree.status, child.status, child.halt_count) == (IDLE, IDLE, 1)
    tree.halt()
    assert child.halt_count == 1
    assert tree.tick() is R and child.tick_count == 2
