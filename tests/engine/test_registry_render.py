"""Node registry (schemas, suggestions, building) and the text/DOT renderers."""

from typing import ClassVar

import pytest
from hypothesis import given
from hypothesis import strategies as st

from trees.engine import (
    REGISTRY,
    AlwaysSuccess,
    BehaviorTree,
    Condition,
    NodeConfigError,
    NodeRegistry,
    Param,
    ParamError,
    Port,
    Sequence,
    Status,
    register_node,
    render_tree,
    to_dot,
)


def test_builtins_are_registered_under_bt_cpp_names():
    for name in ["Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback", "ReactiveFallback",
                 "Parallel", "IfThenElse", "WhileDoElse", "Switch", "Inverter", "ForceSuccess",
                 "ForceFailure", "Retry", "Repeat", "Timeout", "Delay", "RunOnce", "KeepRunningUntilFailure",
                 "Precondition", "SubTree", "Scripted", "AlwaysSuccess", "AlwaysFailure", "RetryUntilSuccessful"]:
        assert name in REGISTRY
    assert REGISTRY.get("Selector").cls is REGISTRY.get("Fallback").cls
    assert REGISTRY.get("Retry").params[0].name == "num_attempts"
    assert REGISTRY.names() == sorted(REGISTRY.names())


def test_register_node_with_schema_and_ports():
    registry = NodeRegistry()

    @register_node("IsGripperClosed", registry=registry)
    class GripperClosed(Condition):
        PARAMS: ClassVar = (Param("min_width", float, 0.01, unit="m", doc="narrower counts as closed"),)
        PORTS: ClassVar = (Port.input("robot", object, "robot state"),)

        def check(self):
            return self.read("robot") < self.params["min_width"]

    node_type = registry.get("IsGripperClosed")
    assert node_type.kind == "condition" and node_type.params[0].unit == "m"
    node = node_type.build("closed", {"min_width": 1})
    assert node.params == {"min_width": 1.0} and node.type_name == "IsGripperClosed"
    tree = BehaviorTree(node)
    tree.blackboard["robot"] = 0.005
    assert tree.tick() is Status.SUCCESS
    with pytest.raises(ValueError, match="already registered"):
        registry.register(AlwaysSuccess, "IsGripperClosed")


def test_unknown_type_suggests_close_names():
    with pytest.raises(KeyError, match="did you mean Sequence"):
        REGISTRY.get("Sequnce")
    assert REGISTRY.suggest("fallbak")[0] == "Fallback"


@pytest.mark.parametrize(
    ("params", "fragment"),
    [({}, "needs parameter 'num_attempts'"), ({"num_attempts": "3"}, "wrong type"),
     ({"num_attempts": True}, "wrong type"), ({"tries": 3}, "no parameter 'tries'")],
)
def test_param_errors(params, fragment):
    with pytest.raises(ParamError, match=fragment):
        REGISTRY.get("Retry").build(None, params, children=[AlwaysSuccess()])


def test_build_checks_child_counts():
    with pytest.raises(NodeConfigError):
        REGISTRY.get("AlwaysSuccess").build(children=[AlwaysSuccess()])
    with pytest.raises(NodeConfigError):
        REGISTRY.get("Inverter").build(children=[])


@given(st.floats(allow_nan=False, allow_infinity=False) | st.integers() | st.text() | st.booleans() | st.none())
def test_float_param_accepts_numbers_only(value):
    param = Param("seconds", float, unit="s")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        assert param.coerce(value) == float(value)
    else:
        with pytest.raises(ParamError):
            param.coerce(value)


def test_render_tree_unicode_and_ascii():
    tree = BehaviorTree(Sequence(AlwaysSuccess(name="a"), Sequence(AlwaysSuccess(name="b")), name="root"))
    tree.tick()
    text = render_tree(tree.structure(), tree.statuses())
    assert text.splitlines() == [
        "✔ root (Sequence)",
        "├── ✔ a (AlwaysSuccess)",
        "└── ✔ Sequence",
        "    └── ✔ b (AlwaysSuccess)",
    ]
    ascii_text = render_tree(tree.structure(), {}, unicode=False)
    assert ascii_text.splitlines()[1] == "|-- - a (AlwaysSuccess)"
    assert ascii_text.isascii()


def test_dot_export_has_every_node_and_edge():
    tree = BehaviorTree(Sequence(AlwaysSuccess(name='say "hi"'), AlwaysSuccess(), name="root"))
    tree.tick()
    dot = to_dot(tree.structure(), tree.statuses(), title="t")
    assert dot.startswith('digraph "t" {') and dot.rstrip().endswith("}")
    assert dot.count(" -> ") == 2 and "n0 -> n1;" in dot
    assert 'say \\"hi\\"' in dot and "palegreen" in dot
