"""BehaviorTree: ids, paths, lookup, structure, observers, stateful actions, errors, halt properties."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drivers.clock import SimClock
from trees.engine import (
    AlwaysSuccess,
    BehaviorTree,
    Fallback,
    IfThenElse,
    Inverter,
    NodeTickError,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    Retry,
    Scripted,
    Sequence,
    SequenceWithMemory,
    StatefulAction,
    Status,
    StatusRecorder,
    Timeout,
    WhileDoElse,
)

R, S, F, IDLE = Status.RUNNING, Status.SUCCESS, Status.FAILURE, Status.IDLE


def test_ids_paths_and_unique_sibling_names():
    tree = BehaviorTree(Sequence(AlwaysSuccess(), AlwaysSuccess(), Fallback(AlwaysSuccess(name="x")), name="root"))
    assert [n.id for n in tree] == list(range(5))
    assert [n.path for n in tree] == [
        "root", "root/AlwaysSuccess", "root/AlwaysSuccess#2", "root/Fallback", "root/Fallback/x",
    ]
    assert tree.node("x").path == "root/Fallback/x"
    assert tree.status_of("root/Fallback/x") is IDLE
    with pytest.raises(KeyError, match="no node named"):
        tree.node("missing")


def test_ambiguous_name_lookup_needs_a_path():
    tree = BehaviorTree(Sequence(Sequence(AlwaysSuccess(name="a")), Fallback(AlwaysSuccess(name="a"))))
    with pytest.raises(KeyError, match="ambiguous"):
        tree.node("a")
    assert tree.node("Sequence/Fallback/a").name == "a"


def test_structure_describes_every_node():
    tree = BehaviorTree(Retry(AlwaysSuccess(), num_attempts=2, name="r"))
    root, leaf = tree.structure()
    assert (root.id, root.parent_id, root.type_name, root.kind, root.params) == (
        0, None, "Retry", "decorator", {"num_attempts": 2},
    )
    assert (leaf.parent_id, leaf.path, leaf.depth) == (0, "r/AlwaysSuccess", 1)


def test_a_node_belongs_to_one_tree():
    leaf = AlwaysSuccess()
    BehaviorTree(leaf)
    with pytest.raises(ValueError, match="already belongs"):
        BehaviorTree(Sequence(leaf))


def test_status_change_stream_reports_only_real_changes():
    clock = SimClock()
    leaf = Scripted("a", statuses=["RUNNING", "RUNNING", "SUCCESS"])
    tree = BehaviorTree(Sequence(leaf, name="s"), clock=clock)
    recorder = StatusRecorder()
    tree.add_observer(recorder)
    for _ in range(4):
        tree.tick()
        clock.advance(0.25)
    assert recorder.transitions("s/a") == [("IDLE", "RUNNING"), ("RUNNING", "SUCCESS")]
    change = [c for c in recorder.changes if c.path == "s/a"][1]
    assert (change.node_id, change.time) == (1, 0.5)
    assert [(t.tick, t.time, t.status) for t in recorder.ticks] == [
        (1, 0.0, R), (2, 0.25, R), (3, 0.5, S), (4, 0.75, S),
    ]


def test_removed_observer_gets_nothing():
    tree = BehaviorTree(Scripted(statuses=["RUNNING", "SUCCESS"]))
    recorder = StatusRecorder()
    tree.add_observer(recorder)
    tree.remove_observer(recorder)
    tree.tick()
    tree.tick()
    assert recorder.changes == [] and recorder.ticks == []
    assert tree._change_listeners == [] and tree.observers == ()


class Move(StatefulAction):
    """Finishes after `steps` on_running calls; counts calls."""

    def __init__(self, steps, **kw):
        super().__init__(**kw)
        self.steps = steps
        self.calls = []

    def on_start(self):
        self.calls.append("start")
        self.left = self.steps
        return R

    def on_running(self):
        self.calls.append("running")
        self.left -= 1
        return S if self.left == 0 else R

    def on_halted(self):
        self.calls.append("halted")


def test_stateful_action_lifecycle():
    move = Move(2)
    tree = BehaviorTree(move)
    assert [tree.tick() for _ in range(3)] == [R, R, S]
    assert move.calls == ["start", "running", "running"]
    tree.tick()
    tree.halt()
    assert move.calls[-2:] == ["start", "halted"]


def test_stateful_action_halted_by_timeout():
    clock = SimClock()
    move = Move(100)
    tree = BehaviorTree(Timeout(move, seconds=0.2), clock=clock)
    for _ in range(3):
        tree.tick()
        clock.advance(0.1)
    assert move.calls.count("halted") == 1 and tree.status is F


class Boom(StatefulAction):
    def on_start(self):
        raise ZeroDivisionError("bad")


def test_node_errors_name_the_node():
    tree = BehaviorTree(Sequence(Inverter(Boom(name="boom")), name="m"))
    with pytest.raises(NodeTickError) as info:
        tree.tick()
    assert info.value.path == "m/Inverter/boom"
    assert isinstance(info.value.cause, ZeroDivisionError)


# -- properties over random trees of scripted leaves ---------------------------------------------------

STATUS_NAMES = st.sampled_from(["RUNNING", "SUCCESS", "FAILURE"])
COMPOSITES = [Sequence, SequenceWithMemory, ReactiveSequence, Fallback, ReactiveFallback, Parallel]


def leaves():
    return st.builds(
        lambda s, after: Scripted(statuses=s, after=after),
        st.lists(STATUS_NAMES, min_size=1, max_size=5),
        st.sampled_from(["hold", "repeat"]),
    )


def grow(children):
    composite = st.builds(
        lambda cls, kids: cls(*kids), st.sampled_from(COMPOSITES), st.lists(children, min_size=1, max_size=4)
    )
    decorated = st.builds(lambda kid: Retry(kid, num_attempts=2), children)
    branching = st.builds(lambda a, b, c: IfThenElse(a, b, c), children, children, children)
    reactive = st.builds(lambda a, b, c: WhileDoElse(a, b, c), children, children, children)
    return composite | decorated | branching | reactive


random_trees = st.recursive(leaves(), grow, max_leaves=14)


def running_ok(tree):
    """No node below a non-RUNNING node is RUNNING."""
    return not any(n.status is R and n.parent is not None and n.parent.status is not R for n in tree)


@given(random_trees, st.integers(min_value=1, max_value=8))
def test_running_nodes_sit_under_running_parents_and_halt_reaches_each_once(root, n_ticks):
    tree = BehaviorTree(root, clock=SimClock())
    for _ in range(n_ticks):
        tree.tick()
        assert running_ok(tree)
    running_leaves = [n for n in tree if isinstance(n, Scripted) and n.status is R]
    before = {id(n): n.halt_count for n in tree if isinstance(n, Scripted)}
    tree.halt()
    assert all(n.status is not R for n in tree)
    for leaf in (n for n in tree if isinstance(n, Scripted)):
        expected = before[id(leaf)] + (1 if leaf in running_leaves else 0)
        assert leaf.halt_count == expected
    tree.halt()
    assert all(n.halt_count == before[id(n)] + (n in running_leaves) for n in tree if isinstance(n, Scripted))


@given(random_trees, st.integers(min_value=1, max_value=6))
def test_change_stream_replays_to_the_live_statuses(root, n_ticks):
    tree = BehaviorTree(root, clock=SimClock())
    recorder = StatusRecorder()
    tree.add_observer(recorder)
    for _ in range(n_ticks):
        tree.tick()
    tree.halt()
    replay = {n.id: IDLE for n in tree}
    for change in recorder.changes:
        assert replay[change.node_id] is change.old and change.old is not change.new
        replay[change.node_id] = change.new
    assert replay == tree.statuses()


def test_emitted_events_equal_the_event_type_built_normally():
    from trees.engine import StatusChange

    recorder = StatusRecorder()
    tree = BehaviorTree(AlwaysSuccess(name="a"), clock=SimClock(2.0))
    tree.add_observer(recorder)
    tree.tick()
    (event,) = recorder.changes
    assert type(event) is StatusChange
    assert event == StatusChange(0, "a", IDLE, S, 2.0)


def test_names_with_a_slash_are_rejected():
    from trees.engine import NodeConfigError

    with pytest.raises(NodeConfigError, match="without '/'"):
        AlwaysSuccess(name="a/b")
