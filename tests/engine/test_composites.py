"""Control nodes: ticks, statuses and halts, BT.CPP v4 semantics and the documented choices."""

import pytest

from trees.engine import (
    AlwaysFailure,
    AlwaysSuccess,
    Fallback,
    IfThenElse,
    NodeConfigError,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    Scripted,
    Sequence,
    SequenceWithMemory,
    Status,
    Switch,
    WhileDoElse,
)

R, S, F, IDLE = Status.RUNNING, Status.SUCCESS, Status.FAILURE, Status.IDLE


def sc(name, *statuses, after="hold"):
    return Scripted(name, statuses=list(statuses), after=after)


def run_ticks(tree, n):
    return [tree.tick() for _ in range(n)]


class TestSequence:
    def test_all_success_in_one_tick(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "SUCCESS")
        tree = make_tree(Sequence(a, b))
        assert tree.tick() is S
        assert (a.tick_count, b.tick_count) == (1, 1)

    def test_resumes_at_running_child_without_reticking_earlier(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "RUNNING", "RUNNING", "SUCCESS")
        tree = make_tree(Sequence(a, b))
        assert run_ticks(tree, 3) == [R, R, S]
        assert a.tick_count == 1 and b.tick_count == 3

    def test_failure_stops_and_restarts_from_first_child(self, make_tree):
        a, b, c = sc("a", "SUCCESS"), sc("b", "FAILURE", "SUCCESS"), sc("c", "SUCCESS")
        tree = make_tree(Sequence(a, b, c))
        assert tree.tick() is F
        assert c.tick_count == 0
        assert tree.tick() is S
        assert (a.tick_count, b.tick_count, c.tick_count) == (2, 2, 1)

    def test_halt_reaches_running_child_and_rewinds(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "RUNNING")
        tree = make_tree(Sequence(a, b))
        tree.tick()
        tree.halt()
        assert b.halt_count == 1 and b.status is IDLE and tree.status is IDLE
        assert a.status is S  # finished nodes keep their status
        tree.tick()
        assert a.tick_count == 2

    def test_needs_a_child(self):
        with pytest.raises(NodeConfigError):
            Sequence()


class TestSequenceWithMemory:
    def test_failure_keeps_position(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "FAILURE", "SUCCESS")
        tree = make_tree(SequenceWithMemory(a, b))
        assert tree.tick() is F
        assert tree.tick() is S
        assert a.tick_count == 1 and b.tick_count == 2

    def test_halt_keeps_position(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "RUNNING", "RUNNING", "SUCCESS")
        tree = make_tree(SequenceWithMemory(a, b))
        tree.tick()
        tree.halt()
        assert b.halt_count == 1
        assert tree.tick() is R
        assert a.tick_count == 1

    def test_success_rewinds_and_reset_forgets(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "FAILURE", "SUCCESS")
        tree = make_tree(SequenceWithMemory(a, b))
        tree.tick()
        tree.reset()
        assert all(n.status is IDLE for n in tree)
        tree.tick()
        assert a.tick_count == 2


class TestReactiveSequence:
    def test_reticks_conditions_every_tick(self, make_tree):
        cond, act = sc("cond", "SUCCESS"), sc("act", "RUNNING", "RUNNING", "SUCCESS")
        tree = make_tree(ReactiveSequence(cond, act))
        assert run_ticks(tree, 3) == [R, R, S]
        assert cond.tick_count == 3

    def test_failing_condition_halts_running_child(self, make_tree):
        cond, act = sc("cond", "SUCCESS", "FAILURE"), sc("act", "RUNNING")
        tree = make_tree(ReactiveSequence(cond, act))
        assert tree.tick() is R
        assert tree.tick() is F
        assert act.halt_count == 1 and act.status is IDLE

    def test_running_earlier_child_halts_later_running_child(self, make_tree):
        first = sc("first", "SUCCESS", "RUNNING")
        second = sc("second", "RUNNING")
        tree = make_tree(ReactiveSequence(first, second))
        tree.tick()
        assert tree.tick() is R
        assert second.halt_count == 1 and second.tick_count == 1


class TestFallback:
    def test_first_success_wins(self, make_tree):
        a, b, c = sc("a", "FAILURE"), sc("b", "SUCCESS"), sc("c", "SUCCESS")
        tree = make_tree(Fallback(a, b, c))
        assert tree.tick() is S
        assert c.tick_count == 0

    def test_all_fail(self, make_tree):
        tree = make_tree(Fallback(AlwaysFailure(), AlwaysFailure()))
        assert tree.tick() is F

    def test_resumes_at_running_child(self, make_tree):
        a, b = sc("a", "FAILURE"), sc("b", "RUNNING", "SUCCESS")
        tree = make_tree(Fallback(a, b))
        assert run_ticks(tree, 2) == [R, S]
        assert a.tick_count == 1

    def test_halt(self, make_tree):
        a, b = sc("a", "FAILURE"), sc("b", "RUNNING")
        tree = make_tree(Fallback(a, b))
        tree.tick()
        tree.halt()
        assert b.halt_count == 1
        tree.tick()
        assert a.tick_count == 2


class TestReactiveFallback:
    def test_recovered_condition_halts_running_fallback_action(self, make_tree):
        cond = sc("cond", "FAILURE", "FAILURE", "SUCCESS")
        act = sc("act", "RUNNING")
        tree = make_tree(ReactiveFallback(cond, act))
        assert run_ticks(tree, 3) == [R, R, S]
        assert act.halt_count == 1 and act.tick_count == 2 and cond.tick_count == 3

    def test_all_fail(self, make_tree):
        tree = make_tree(ReactiveFallback(sc("a", "FAILURE"), sc("b", "FAILURE")))
        assert tree.tick() is F


class TestParallel:
    def test_default_needs_all_successes(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "RUNNING", "SUCCESS")
        tree = make_tree(Parallel(a, b))
        assert run_ticks(tree, 2) == [R, S]
        assert a.tick_count == 1  # finished children are not ticked again (BT.CPP v4)

    def test_success_threshold_halts_the_rest_early(self, make_tree):
        a, b, c = sc("a", "SUCCESS"), sc("b", "RUNNING"), sc("c", "RUNNING")
        tree = make_tree(Parallel(b, a, c, success_count=1))
        assert tree.tick() is S
        assert b.halt_count == 1 and b.status is IDLE
        assert c.tick_count == 0  # decided before c was reached: not ticked in that tick

    def test_failure_threshold(self, make_tree):
        a, b = sc("a", "FAILURE"), sc("b", "RUNNING")
        tree = make_tree(Parallel(b, a, success_count=1, failure_count=1))
        assert tree.tick() is F
        assert b.halt_count == 1

    def test_fails_once_success_is_out_of_reach(self, make_tree):
        kids = [sc("a", "FAILURE"), sc("b", "FAILURE"), sc("c", "RUNNING")]
        tree = make_tree(Parallel(*kids, success_count=2, failure_count=3))
        assert tree.tick() is F
        assert kids[2].tick_count == 0

    def test_negative_thresholds_count_from_all(self, make_tree):
        node = Parallel(AlwaysSuccess(), AlwaysSuccess(), AlwaysSuccess(), success_count=-2, failure_count=-1)
        assert (node.success_threshold, node.failure_threshold) == (2, 3)

    def test_threshold_larger_than_children_is_a_config_error(self):
        with pytest.raises(NodeConfigError):
            Parallel(AlwaysSuccess(), success_count=3)

    def test_restarts_after_finishing(self, make_tree):
        a, b = sc("a", "SUCCESS"), sc("b", "RUNNING", "SUCCESS")
        tree = make_tree(Parallel(a, b))
        run_ticks(tree, 2)
        tree.tick()
        assert a.tick_count == 2

    def test_nested_halt_reaches_every_running_leaf_once(self, make_tree):
        leaves = [sc(f"l{i}", "RUNNING") for i in range(4)]
        inner = [Parallel(leaves[0], leaves[1], name="p1"), ReactiveSequence(leaves[2], name="r"),
                 Sequence(leaves[3], name="s")]
        tree = make_tree(Parallel(*inner))
        assert run_ticks(tree, 2) == [R, R]
        tree.halt()
        assert [leaf.halt_count for leaf in leaves] == [1, 1, 1, 1]
        assert all(node.status is IDLE for node in tree)
        tree.halt()  # halting IDLE nodes is a no-op
        assert [leaf.halt_count for leaf in leaves] == [1, 1, 1, 1]


class TestIfThenElse:
    def test_then_branch(self, make_tree):
        then, other = sc("then", "RUNNING", "SUCCESS"), sc("else", "SUCCESS")
        cond = sc("cond", "SUCCESS", "FAILURE")
        tree = make_tree(IfThenElse(cond, then, other))
        assert run_ticks(tree, 2) == [R, S]
        assert cond.tick_count == 1  # not re-checked while the branch runs
        assert tree.tick() is S and other.tick_count == 1

    def test_two_children_false_condition_fails(self, make_tree):
        tree = make_tree(IfThenElse(AlwaysFailure(), AlwaysSuccess()))
        assert tree.tick() is F

    def test_running_condition(self, make_tree):
        tree = make_tree(IfThenElse(sc("c", "RUNNING", "SUCCESS"), AlwaysSuccess()))
        assert run_ticks(tree, 2) == [R, S]

    def test_halt_resets_branch(self, make_tree):
        cond, then = sc("cond", "SUCCESS"), sc("then", "RUNNING")
        tree = make_tree(IfThenElse(cond, then))
        tree.tick()
        tree.halt()
        assert then.halt_count == 1
        tree.tick()
        assert cond.tick_count == 2

    def test_child_count(self):
        with pytest.raises(NodeConfigError):
            IfThenElse(AlwaysSuccess())
        with pytest.raises(NodeConfigError):
            IfThenElse(*(AlwaysSuccess() for _ in range(4)))


class TestWhileDoElse:
    def test_condition_change_halts_running_branch(self, make_tree):
        cond = sc("cond", "SUCCESS", "FAILURE", "SUCCESS")
        do, other = sc("do", "RUNNING"), sc("else", "RUNNING")
        tree = make_tree(WhileDoElse(cond, do, other))
        assert run_ticks(tree, 3) == [R, R, R]
        assert do.halt_count == 1 and other.halt_count == 1
        assert do.status is R and other.status is IDLE

    def test_two_children_false_condition_halts_and_fails(self, make_tree):
        cond, do = sc("cond", "SUCCESS", "FAILURE"), sc("do", "RUNNING")
        tree = make_tree(WhileDoElse(cond, do))
        assert run_ticks(tree, 2) == [R, F]
        assert do.halt_count == 1


class TestSwitch:
    def test_picks_case_and_default(self, make_tree):
        a, b, default = sc("a", "SUCCESS"), sc("b", "SUCCESS"), sc("d", "FAILURE")
        tree = make_tree(Switch(a, b, default, cases=["one", 2], remap={"variable": "mode"}))
        tree.blackboard["mode"] = "one"
        assert tree.tick() is S and a.tick_count == 1
        tree.blackboard["mode"] = "2"  # compared as strings too
        assert tree.tick() is S and b.tick_count == 1
        tree.blackboard["mode"] = "other"
        assert tree.tick() is F and default.tick_count == 1

    def test_case_change_halts_running_child(self, make_tree):
        a, default = sc("a", "RUNNING"), sc("d", "RUNNING")
        tree = make_tree(Switch(a, default, cases=["x"]))
        tree.blackboard["variable"] = "x"
        tree.tick()
        tree.blackboard["variable"] = "y"
        tree.tick()
        assert a.halt_count == 1 and default.status is R

    def test_children_must_match_cases(self):
        with pytest.raises(NodeConfigError):
            Switch(AlwaysSuccess(), AlwaysSuccess(), cases=["a", "b"])
