"""Blackboard: declared ports, scopes with remapping, load-time read checks, run-time write checks."""

from typing import ClassVar

import pytest

from trees.engine import (
    BehaviorTree,
    BlackboardError,
    NodeConfigError,
    NodeTickError,
    Port,
    Scope,
    Sequence,
    Status,
    SubTree,
    SyncAction,
)


class Produce(SyncAction):
    PORTS: ClassVar = (Port.output("out", int),)

    def execute(self):
        self.write("out", 7)
        return Status.SUCCESS


class Consume(SyncAction):
    PORTS: ClassVar = (Port.input("inp", int),)

    def execute(self):
        self.seen = self.read("inp")
        return Status.SUCCESS


class WriteUndeclared(SyncAction):
    PORTS: ClassVar = (Port.output("out", int),)

    def execute(self):
        self.write("other", 1)
        return Status.SUCCESS


class WriteWrongType(SyncAction):
    PORTS: ClassVar = (Port.output("out", int),)

    def execute(self):
        self.write("out", "seven")
        return Status.SUCCESS


class ReadsText(SyncAction):
    PORTS: ClassVar = (Port.input("out", str),)

    def execute(self):
        return Status.SUCCESS


def test_scope_resolution_rules():
    root = Scope()
    sub = Scope("main/pick", root, {"piece": "current_piece"}, autoremap=False)
    assert sub.resolve("piece") == "current_piece"
    assert sub.resolve("grasp") == "main/pick:grasp"
    assert sub.resolve("@grasp") == "grasp"
    assert sub.resolve("robot", frozenset({"robot"})) == "robot"
    assert Scope("p", root, {}, autoremap=True).resolve("x") == "x"
    nested = Scope("main/pick/inner", sub, {"p": "piece"})
    assert nested.resolve("p") == "current_piece"


def test_remapped_write_then_read_through_subtree():
    consume = Consume(remap={"inp": "value"})
    tree = BehaviorTree(
        Sequence(Produce(remap={"out": "shared"}), SubTree(consume, "sub", remap={"value": "shared"}))
    )
    assert tree.check_blackboard() == []
    assert tree.tick() is Status.SUCCESS
    assert consume.seen == 7 and tree.blackboard["shared"] == 7


def test_subtree_local_entries_do_not_leak():
    tree = BehaviorTree(Sequence(Produce(), SubTree(Consume(remap={"inp": "out"}), "sub")))
    problems = tree.check_blackboard()
    assert [(p.port, p.key) for p in problems] == [("inp", "Sequence/sub:out")]


def test_read_nobody_writes_is_a_load_time_problem_unless_provided():
    tree = BehaviorTree(Consume(remap={"inp": "robot"}), global_keys={"robot"})
    assert [p.key for p in tree.check_blackboard()] == ["robot"]
    assert tree.check_blackboard({"robot": int}) == []


def test_type_mismatch_between_writer_and_reader():
    tree = BehaviorTree(Sequence(Produce(), ReadsText()))
    (problem,) = tree.check_blackboard()
    assert "written as int but read as str" in problem.message


def test_write_undeclared_raises_at_run_time():
    tree = BehaviorTree(WriteUndeclared())
    with pytest.raises(NodeTickError) as info:
        tree.tick()
    assert isinstance(info.value.cause, BlackboardError)
    assert "undeclared port 'other'" in str(info.value)


def test_write_wrong_type_raises():
    with pytest.raises(NodeTickError, match="declared as int"):
        BehaviorTree(WriteWrongType()).tick()


def test_read_before_write_raises_clearly():
    with pytest.raises(NodeTickError, match="before anything wrote it"):
        BehaviorTree(Consume()).tick()


def test_remap_of_unknown_port_is_a_config_error():
    with pytest.raises(NodeConfigError, match="no port 'nope'"):
        Consume(remap={"nope": "x"})
