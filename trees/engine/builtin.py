"""Registers the built-in node types (BT.CPP names, plus BT.CPP aliases) in the default registry."""

from __future__ import annotations

from trees.engine import composites, decorators, leaves
from trees.engine.registry import REGISTRY, NodeRegistry

BUILTIN_TYPES = (
    leaves.AlwaysSuccess,
    leaves.AlwaysFailure,
    leaves.AlwaysRunning,
    leaves.Scripted,
    composites.Sequence,
    composites.SequenceWithMemory,
    composites.ReactiveSequence,
    composites.Fallback,
    composites.ReactiveFallback,
    composites.Parallel,
    composites.IfThenElse,
    composites.WhileDoElse,
    composites.Switch,
    decorators.Inverter,
    decorators.ForceSuccess,
    decorators.ForceFailure,
    decorators.Retry,
    decorators.Repeat,
    decorators.Timeout,
    decorators.Delay,
    decorators.RunOnce,
    decorators.KeepRunningUntilFailure,
    decorators.Precondition,
    decorators.SubTree,
)

# BT.CPP's longer names, accepted in missions as aliases.
ALIASES = {
    "RetryUntilSuccessful": decorators.Retry,
    "Selector": composites.Fallback,
}


def register_builtins(registry: NodeRegistry = REGISTRY) -> None:
    """Add every built-in type (idempotent)."""
    for cls in BUILTIN_TYPES:
        registry.register(cls, cls.__name__, replace=True)
    for alias, cls in ALIASES.items():
        registry.register(cls, alias, replace=True)


register_builtins()
