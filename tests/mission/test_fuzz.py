"""Mission fuzzer: mutated valid missions either load or raise MissionError, never anything else."""

from pathlib import Path
from typing import ClassVar

import yaml
from hypothesis import given
from hypothesis import strategies as st

from drivers.clock import SimClock
from trees.engine import REGISTRY, NodeTickError, Port, Status, SyncAction
from trees.mission import MissionError, load_mission_text, parse_substitutions, parse_yaml


class Produce(SyncAction):
    """Writes an int."""

    PORTS: ClassVar = (Port.output("out", int),)

    def execute(self):
        self.write("out", 1)
        return Status.SUCCESS


class Consume(SyncAction):
    """Reads an int."""

    PORTS: ClassVar = (Port.input("inp", int),)

    def execute(self):
        self.read("inp")
        return Status.SUCCESS


REG = REGISTRY.copy()
REG.register(Produce)
REG.register(Consume)

SEEDS = [
    (Path(__file__).resolve().parents[2] / "trees/missions/demo.yaml").read_text(),
    """\
mission: ports
rate_hz: 50
clock: wall
blackboard: {mode: a}
driver: {backend: sim, seed: 1}
faults: [{when: grasp, fault: slip}]
subtrees:
  Use:
    Sequence:
      children:
        - Consume: {remap: {inp: value}}
        - Precondition: {equals: a, remap: {value: "@mode"}, child: AlwaysSuccess}
tree:
  ReactiveSequence:
    name: root
    children:
      - Produce: {name: make, remap: {out: shared}}
      - SubTree: {ref: Use, name: use, remap: {value: shared}}
      - Use: {autoremap: false, remap: {value: shared}}
      - WhileDoElse:
          children: [AlwaysSuccess, {Repeat: {num_cycles: 2, child: AlwaysSuccess}}, AlwaysFailure]
      - IfThenElse: {children: [AlwaysFailure, AlwaysSuccess, {RunOnce: {child: AlwaysSuccess}}]}
      - Timeout:
          seconds: 0.2
          child: {Scripted: {statuses: [RUNNING, SUCCESS], after: repeat, writes: {out: 2}, remap: {out: x}}}
      - Switch: {cases: [a, 1], remap: {variable: "@mode"}, children: [AlwaysSuccess, AlwaysFailure, AlwaysSuccess]}
      - Parallel:
          success_count: -2
          failure_count: 2
          children: [AlwaysSuccess, AlwaysRunning, {KeepRunningUntilFailure: {child: AlwaysFailure}}]
""",
]

PALETTE = list(":-[]{}\t !&*#'\",|>@%\n") + ["  ", "- ", ": ", "name", "child", "children", "SubTree", "ref",
                                              "1e999", "-1", "null", "true", "~", "<<: *a", "&a ", "*a"]


def loads_or_mission_error(text: str) -> None:
    try:
        mission = load_mission_text(text, file="fuzz.yaml", registry=REG)
    except MissionError as exc:
        message = str(exc)
        assert message.startswith("fuzz.yaml") and "\n" not in message
        return
    clock = SimClock()
    mission.tree.clock = clock
    for _ in range(5):
        try:
            mission.tree.tick()
        except NodeTickError:
            break
        clock.advance(0.1)


@st.composite
def text_mutations(draw):
    text = draw(st.sampled_from(SEEDS))
    lines = text.split("\n")
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "duplicate", "insert", "replace", "swap", "truncate"]))
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete" and len(lines) > 1:
            del lines[i]
        elif op == "duplicate":
            lines.insert(i, lines[i])
        elif op == "insert":
            col = draw(st.integers(0, len(lines[i])))
            token = draw(st.sampled_from(PALETTE) | st.text(max_size=3))
            lines[i] = lines[i][:col] + token + lines[i][col:]
        elif op == "replace" and lines[i]:
            col = draw(st.integers(0, len(lines[i]) - 1))
            lines[i] = lines[i][:col] + draw(st.sampled_from(PALETTE)) + lines[i][col + 1:]
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "truncate":
            lines = lines[: i + 1]
    return "\n".join(lines)


scalars = (st.none() | st.booleans() | st.integers(-5, 5) | st.floats(allow_nan=True) | st.text(max_size=8)
           | st.sampled_from(["Sequence", "Retry", "AlwaysSuccess", "SubTree", "Use", "RUNNING", "@mode"]))
values = st.recursive(scalars, lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
                      max_leaves=6)


def paths_of(data, prefix=()):
    yield prefix
    if isinstance(data, dict):
        for key, value in data.items():
            yield from paths_of(value, (*prefix, key))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            yield from paths_of(value, (*prefix, index))


@st.composite
def structure_mutations(draw):
    data = yaml.safe_load(draw(st.sampled_from(SEEDS)))
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in paths_of(data) if p]
        path = draw(st.sampled_from(paths))
        parent = data
        for step in path[:-1]:
            parent = parent[step]
        last = path[-1]
        op = draw(st.sampled_from(["replace", "delete", "rename", "add"]))
        if op == "replace":
            parent[last] = draw(values)
        elif op == "delete":
            del parent[last]
        elif op == "rename" and isinstance(parent, dict):
            parent[draw(st.text(max_size=8) | st.sampled_from(["name", "children", "child", "remap", "ref", "writes", "cases"]))] = (
                parent.pop(last))
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.text(max_size=8))] = draw(values)
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def test_seeds_are_valid():
    for seed in SEEDS:
        load_mission_text(seed, file="fuzz.yaml", registry=REG)


@given(text_mutations())
def test_text_mutations_only_raise_mission_error(text):
    loads_or_mission_error(text)


@given(structure_mutations())
def test_structure_mutations_only_raise_mission_error(text):
    loads_or_mission_error(text)


@given(st.text(max_size=60))
def test_arbitrary_text_only_raises_mission_error(text):
    loads_or_mission_error(text)


def test_alias_bomb_and_deep_nesting_are_mission_errors():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefg", "bcdefgh", strict=True)
    ) + "tree: AlwaysSuccess\n"
    for text in (bomb, "tree: " + "[" * 1200, "tree:\n" + "".join("  " * i + "- Inverter:\n" for i in range(1, 300))):
        loads_or_mission_error(text)


RULES_SEED = """\
substitutions:
  - name: "grasp*"
    scripted: [RUNNING, FAILURE]
    after: repeat
  - type: Delay
    node: ForceSuccess
    params: {}
  - path: "demo/look/*"
    node: Scripted
    params: {statuses: [SUCCESS], writes: {out: 1}}
"""


@st.composite
def rule_mutations(draw):
    lines = RULES_SEED.split("\n")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        col = draw(st.integers(0, len(lines[i])))
        lines[i] = lines[i][:col] + draw(st.sampled_from(PALETTE) | st.text(max_size=3)) + lines[i][col + 1:]
    return "\n".join(lines)


@given(rule_mutations())
def test_mutated_substitution_rules_only_raise_mission_error(text):
    demo = SEEDS[0]
    try:
        rules = parse_substitutions(parse_yaml(text, "rules.yaml"), "rules.yaml")
    except MissionError as exc:
        assert str(exc).startswith("rules.yaml") and "\n" not in str(exc)
        return
    try:
        load_mission_text(demo, file="fuzz.yaml", registry=REG, substitutions=rules)
    except MissionError as exc:
        assert "\n" not in str(exc)
