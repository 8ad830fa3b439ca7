"""Every kind of bad mission gives one MissionError at file:line:column saying what was found and expected."""

from typing import ClassVar

import pytest

from trees.engine import REGISTRY, Port, Status, SyncAction
from trees.mission import MissionError, load_mission, load_mission_text, load_substitutions


class Consume(SyncAction):
    """Reads an int."""

    PORTS: ClassVar = (Port.input("inp", int),)

    def execute(self):
        return Status.SUCCESS


REG = REGISTRY.copy()
REG.register(Consume)

CASES = [
    ("unknown type",
     "tree:\n  Sequnce:\n    children: [AlwaysSuccess]\n",
     "m.yaml:2:3: unknown node type 'Sequnce'; did you mean 'Sequence'"),
    ("unknown param",
     "tree:\n  Retry: {num_atempts: 3, child: AlwaysSuccess}\n",
     "m.yaml:2:11: Retry has no parameter 'num_atempts'; did you mean 'num_attempts'?"),
    ("missing param",
     "tree:\n  Retry:\n    child: AlwaysSuccess\n",
     "m.yaml:2:3: Retry needs parameter 'num_attempts' (found nothing; expected num_attempts: int"),
    ("wrong type",
     "tree:\n  Delay:\n    seconds: soon\n    child: AlwaysSuccess\n",
     "m.yaml:3:14: Delay: parameter 'seconds' has the wrong type (found str 'soon'; expected float (s))"),
    ("wrong choice",
     "tree: {Scripted: {statuses: [SUCCESS], after: forever}}\n",
     "m.yaml:1:47: Scripted: parameter 'after' has a value outside its choices"),
    ("bad scripted status",
     "tree: {Scripted: {statuses: [DONE]}}\n",
     "m.yaml:1:8: Scripted: statuses: 'DONE' is not one of RUNNING, SUCCESS, FAILURE"),
    ("too few children",
     "tree:\n  IfThenElse:\n    children: [AlwaysSuccess]\n",
     "m.yaml:3:15: IfThenElse has the wrong number of children (found 1; expected 2 to 3 children)"),
    ("leaf with children",
     "tree:\n  AlwaysSuccess:\n    children: [AlwaysSuccess]\n",
     "m.yaml:3:5: AlwaysSuccess is a leaf and takes no children"),
    ("decorator without child",
     "tree:\n  Inverter: {}\n",
     "m.yaml:2:3: Inverter needs a child (found none; expected 'child: NODE')"),
    ("control node with child",
     "tree:\n  Sequence: {child: AlwaysSuccess}\n",
     "m.yaml:2:14: Sequence is a control node: use 'children'"),
    ("cyclic subtrees",
     "subtrees:\n  A: {SubTree: {ref: B}}\n  B:\n    Sequence:\n      children: [A]\ntree: A\n",
     "m.yaml:5:18: cyclic subtree reference: A -> B -> A"),
    ("unknown subtree",
     "subtrees:\n  PickPlace: AlwaysSuccess\ntree: {SubTree: {ref: PickPlce}}\n",
     "m.yaml:3:23: unknown subtree 'PickPlce'; did you mean 'PickPlace'?"),
    ("unknown port",
     "tree: {Consume: {remap: {input: x}}}\n",
     "m.yaml:1:26: Consume has no port 'input'; did you mean 'inp'?"),
    ("duplicate names",
     "tree:\n  Sequence:\n    children:\n      - AlwaysSuccess: {name: a}\n      - AlwaysFailure: {name: a}\n",
     "m.yaml:5:31: duplicate node name 'a' (found 'a' again; expected unique names (first at m.yaml:4:31))"),
    ("duplicate yaml keys",
     "tree: AlwaysSuccess\nrate_hz: 5\nrate_hz: 6\n",
     "m.yaml:3:1: duplicate key 'rate_hz'"),
    ("tab indentation",
     "tree:\n\tAlwaysSuccess\n",
     "m.yaml:2:1: a tab character in YAML indentation (found a tab; expected spaces for indentation)"),
    ("syntax error",
     "tree: {Sequence: {children: [AlwaysSuccess}\n",
     "m.yaml:1:43: YAML syntax error"),
    ("read nobody writes",
     "tree:\n  Sequence:\n    children:\n      - Consume: {remap: {inp: piece_count}}\n",
     "m.yaml:4:32: Consume 'Sequence/Consume' reads 'piece_count' (port 'inp'), but nothing writes or provides it"),
    ("unknown top-level key",
     "rate: 10\ntree: AlwaysSuccess\n",
     "m.yaml:1:1: unknown mission key 'rate'; did you mean 'rate_hz'?"),
    ("missing tree",
     "mission: x\n",
     "m.yaml:1:1: the mission has no 'tree'"),
    ("not a mapping",
     "- AlwaysSuccess\n",
     "m.yaml:1:1: a mission must be a YAML mapping"),
    ("bad clock",
     "clock: realtime\ntree: AlwaysSuccess\n",
     "m.yaml:1:8: 'clock' must be sim or wall (found str 'realtime'; expected sim | wall)"),
    ("bad rate",
     "rate_hz: -5\ntree: AlwaysSuccess\n",
     "m.yaml:1:10: 'rate_hz' must be a number in (0, 10000]"),
    ("two types in one node",
     "tree: {AlwaysSuccess: {}, AlwaysFailure: {}}\n",
     "m.yaml:1:7: a node is written as 'Type: {fields}' or 'Type' (found a mapping with 2 keys"),
    ("bad parallel threshold",
     "tree: {Parallel: {success_count: 3, children: [AlwaysSuccess]}}\n",
     "m.yaml:1:8: Parallel: Parallel success_count 3 does not fit 1 children"),
    ("unsafe tag",
     "tree: !!python/object:os.system AlwaysSuccess\n",
     "m.yaml:1:7: cannot read value"),
    ("bad timestamp",
     "description: 2024-13-45\ntree: AlwaysSuccess\n",
     "m.yaml:1:14: cannot read value"),
]


@pytest.mark.parametrize(("text", "prefix"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_mission_gives_one_located_error(text, prefix):
    with pytest.raises(MissionError) as info:
        load_mission_text(text, file="m.yaml", registry=REG)
    message = str(info.value)
    assert message.startswith(prefix), message
    assert "\n" not in message


def test_cyclic_include(tmp_path):
    (tmp_path / "a.yaml").write_text("include: b.yaml\n")
    (tmp_path / "b.yaml").write_text("include: [a.yaml]\n")
    (tmp_path / "main.yaml").write_text("include: [a.yaml]\ntree: AlwaysSuccess\n")
    with pytest.raises(MissionError, match=r"b\.yaml:1:11: cyclic include: main.yaml -> a.yaml -> b.yaml -> a.yaml"):
        load_mission(tmp_path / "main.yaml")


def test_missing_include_and_missing_file(tmp_path):
    (tmp_path / "main.yaml").write_text("include: [nope.yaml]\ntree: AlwaysSuccess\n")
    with pytest.raises(MissionError, match=r"main\.yaml:1:11: file not found: .*nope\.yaml"):
        load_mission(tmp_path / "main.yaml")
    with pytest.raises(MissionError, match="file not found"):
        load_mission(tmp_path / "absent.yaml")


def test_subtree_defined_twice_across_files(tmp_path):
    (tmp_path / "lib.yaml").write_text("subtrees:\n  S: AlwaysSuccess\n")
    (tmp_path / "main.yaml").write_text("include: lib.yaml\nsubtrees:\n  S: AlwaysFailure\ntree: S\n")
    with pytest.raises(MissionError, match=r"main\.yaml:3:3: subtree 'S' is defined twice.*lib\.yaml:2:3"):
        load_mission(tmp_path / "main.yaml")


def test_bad_substitution_rules(tmp_path):
    rules = tmp_path / "rules.yaml"
    rules.write_text("- name: x\n  scripted: [RUNNING]\n  nodes: Foo\n")
    with pytest.raises(MissionError, match=r"rules\.yaml:3:3: unknown key 'nodes' in a substitution rule"):
        load_substitutions(rules)
    rules.write_text("- name: x\n  type: y\n  scripted: [RUNNING]\n")
    with pytest.raises(MissionError, match=r"rules\.yaml:1:3: a substitution rule needs exactly one of name"):
        load_substitutions(rules)
