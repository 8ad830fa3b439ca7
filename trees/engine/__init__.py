"""A general behavior-tree engine (BehaviorTree.CPP v4 semantics) that imports nothing else of ours.

Nodes, composites and decorators, a scoped blackboard with declared ports, a node registry with parameter
schemas, observers, and ASCII/DOT rendering. See trees/engine/README.md.
"""

from trees.engine.blackboard import Blackboard, BlackboardError, Scope
from trees.engine.builtin import register_builtins
from trees.engine.composites import (
    Fallback,
    IfThenElse,
    Parallel,
    ReactiveFallback,
    ReactiveSequence,
    Sequence,
    SequenceWithMemory,
    Switch,
    WhileDoElse,
)
from trees.engine.decorators import (
    Delay,
    ForceFailure,
    ForceSuccess,
    Inverter,
    KeepRunningUntilFailure,
    Precondition,
    Repeat,
    Retry,
    RunOnce,
    SubTree,
    Timeout,
)
from trees.engine.events import Observer, StatusChange, TickEvent
from trees.engine.leaves import AlwaysFailure, AlwaysRunning, AlwaysSuccess, Scripted
from trees.engine.node import (
    Condition,
    ControlNode,
    Decorator,
    Node,
    NodeTickError,
    StatefulAction,
    SyncAction,
)
from trees.engine.observers import BaseObserver, StatusRecorder
from trees.engine.registry import REGISTRY, NodeRegistry, NodeType, register_node
from trees.engine.render import render_tree, to_dot
from trees.engine.schema import REQUIRED, NodeConfigError, Param, ParamError, Port
from trees.engine.status import Status
from trees.engine.tree import BehaviorTree, BlackboardProblem, MonotonicClock, NodeInfo

__all__ = [
    "REGISTRY", "REQUIRED", "AlwaysFailure", "AlwaysRunning", "AlwaysSuccess", "BaseObserver",
    "BehaviorTree", "Blackboard", "BlackboardError", "BlackboardProblem", "Condition", "ControlNode",
    "Decorator", "Delay", "Fallback", "ForceFailure", "ForceSuccess", "IfThenElse", "Inverter",
    "KeepRunningUntilFailure", "MonotonicClock", "Node", "NodeConfigError", "NodeInfo", "NodeRegistry",
    "NodeTickError", "NodeType", "Observer", "Parallel", "Param", "ParamError", "Port", "Precondition",
    "ReactiveFallback", "ReactiveSequence", "Repeat", "Retry", "RunOnce", "Scope", "Scripted", "Sequence",
    "SequenceWithMemory", "StatefulAction", "Status", "StatusChange", "StatusRecorder", "SubTree", "Switch",
    "SyncAction", "TickEvent", "Timeout", "WhileDoElse", "register_builtins", "register_node", "render_tree", "to_dot",
]
