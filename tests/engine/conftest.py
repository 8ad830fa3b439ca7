"""Fixtures for engine tests: a tree factory on a simulated clock."""

from collections.abc import Callable

import pytest

from drivers.clock import SimClock
from trees.engine import BehaviorTree, Node, StatusRecorder


@pytest.fixture
def make_tree() -> Callable[..., BehaviorTree]:
    """make_tree(root, **kw) -> a BehaviorTree on a fresh SimClock with a StatusRecorder attached."""

    def build(root: Node, **kw) -> BehaviorTree:
        tree = BehaviorTree(root, clock=kw.pop("clock", SimClock()), **kw)
        tree.recorder = StatusRecorder()
        tree.add_observer(tree.recorder)
        return tree

    return build
