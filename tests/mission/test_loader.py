"""Loading valid missions: nested nodes, subtrees, includes, ports, sections, substitution."""

import textwrap
from pathlib import Path
from typing import ClassVar

import pytest

from drivers.clock import SimClock
from trees.engine import REGISTRY, Port, Scripted, Status, SyncAction
from trees.mission import (
    MissionError,
    Substitution,
    error_at,
    load_mission,
    load_mission_text,
    load_substitutions,
)

DEMO = Path(__file__).resolve().parents[2] / "trees/missions/demo.yaml"


class Produce(SyncAction):
    """Writes 7 to its output."""

    PORTS: ClassVar = (Port.output("out", int),)

    def execute(self):
        self.write("out", 7)
        return Status.SUCCESS


class Consume(SyncAction):
    """Reads an int."""

    PORTS: ClassVar = (Port.input("inp", int),)

    def execute(self):
        self.seen = self.read("inp")
        return Status.SUCCESS


@pytest.fixture
def registry():
    reg = REGISTRY.copy()
    reg.register(Produce)
    reg.register(Consume)
    return reg


def load(text, **kw):
    return load_mission_text(textwrap.dedent(text), file="m.yaml", **kw)


def run_to_end(tree, limit=100):
    clock = SimClock()
    tree.clock = clock
    for _ in range(limit):
        status = tree.tick()
        if status.is_done:
            return status
        clock.advance(0.1)
    return tree.status


def test_demo_mission_runs_to_success():
    mission = load_mission(DEMO)
    assert (mission.name, mission.rate_hz, mission.clock, mission.timeout_s) == ("demo", 20.0, "sim", 30.0)
    assert run_to_end(mission.tree) is Status.SUCCESS
    assert mission.tree.status_of("quick_place") is Status.IDLE  # halted by its Timeout
    assert mission.tree.node("grasp").tick_count == 4


def test_defaults_and_plain_string_nodes():
    mission = load("""
        tree:
          Sequence:
            children: [AlwaysSuccess, {AlwaysSuccess: }]
        """)
    assert (mission.name, mission.rate_hz, mission.clock, mission.timeout_s) == ("m", 10.0, "sim", None)
    assert [n.path for n in mission.tree] == ["Sequence", "Sequence/AlwaysSuccess", "Sequence/AlwaysSuccess#2"]
    assert mission.tree.tick() is Status.SUCCESS


def test_reserved_sections_are_kept_with_positions():
    mission = load("""
        mission: m
        driver:
          backend: sim
          seed: 3
        faults:
          - {when: transport, fault: slip}
        tree: AlwaysSuccess
        """)
    assert mission.driver == {"backend": "sim", "seed": 3}
    assert mission.driver.value_loc("seed").line == 5
    assert mission.faults[0]["fault"] == "slip" and mission.faults.item_loc(0).line == 7
    assert mission.policy == {} and mission.section("log") == {}
    err = error_at(mission.driver, "seed", "seed must be positive", "3", "> 3")
    assert str(err) == "m.yaml:5:9: seed must be positive (found 3; expected > 3)"


def test_subtrees_by_ref_and_by_name_with_remap(registry):
    mission = load("""
        subtrees:
          Use:
            Consume: {remap: {inp: value}}
        tree:
          Sequence:
            children:
              - Produce: {remap: {out: shared}}
              - SubTree: {ref: Use, name: first, remap: {value: shared}}
              - Use: {name: second, remap: {value: "@shared"}}
        """, registry=registry)
    tree = mission.tree
    assert tree.tick() is Status.SUCCESS
    assert tree.node("Sequence/first/Consume").seen == 7 and tree.node("Sequence/second/Consume").seen == 7
    assert tree.node("first").type_name == "SubTree"


def test_autoremap_and_provided_entries(registry):
    mission = load("""
        subtrees:
          Use: {Consume: {remap: {inp: robot}}}
          Auto: {Consume: {remap: {inp: counter}}}
        blackboard: {counter: 1}
        tree:
          Sequence:
            children:
              - Use
              - Auto: {autoremap: true}
        """, registry=registry, provided={"robot": int})
    mission.tree.blackboard["robot"] = 5
    assert mission.tree.tick() is Status.SUCCESS
    assert mission.tree.node("Sequence/Use/Consume").seen == 5
    assert mission.tree.node("Sequence/Auto/Consume").seen == 1


def test_include_brings_subtrees(tmp_path):
    (tmp_path / "lib.yaml").write_text("subtrees:\n  Twice:\n    Repeat: {num_cycles: 2, child: AlwaysSuccess}\n")
    (tmp_path / "main.yaml").write_text("include: [lib.yaml]\ntree:\n  Twice: {name: t}\n")
    mission = load_mission(tmp_path / "main.yaml")
    assert [mission.tree.tick() for _ in range(2)] == [Status.RUNNING, Status.SUCCESS]


def test_node_locations_point_at_the_type_key():
    mission = load("""
        tree:
          Sequence:
            children:
              - Retry:
                  num_attempts: 2
                  child: AlwaysFailure
        """)
    retry = mission.tree.node("Retry")
    assert (mission.location_of(retry).line, mission.location_of(retry).column) == (5, 9)


def test_decorator_accepts_a_one_element_children_list():
    mission = load("tree: {Inverter: {children: [AlwaysFailure]}}")
    assert mission.tree.tick() is Status.SUCCESS


class TestSubstitution:
    TEXT = """
        tree:
          Sequence:
            name: main
            children:
              - Delay: {seconds: 5, child: {AlwaysSuccess: {name: grasp_piece}}}
              - Retry: {num_attempts: 2, child: {Produce: {name: make}}}
              - Consume: {remap: {inp: out}}
        """

    def test_by_name_glob_with_scripted_leaf(self, registry):
        rules = [Substitution.scripted("grasp*", ["RUNNING", "FAILURE"])]
        mission = load(self.TEXT, registry=registry, substitutions=rules)
        leaf = mission.tree.node("grasp_piece")
        assert isinstance(leaf, Scripted) and leaf.path == "main/Delay/grasp_piece"
        assert "main/Delay/grasp_piece" in mission.substituted

    def test_by_type_keeps_children_for_same_kind(self, registry):
        mission = load(self.TEXT, registry=registry, substitutions=[Substitution("Delay", "type", "ForceSuccess")])
        assert mission.tree.node("main/Delay").type_name == "ForceSuccess"
        assert mission.tree.tick() is Status.SUCCESS

    def test_stand_in_keeps_declared_writes_for_the_load_check(self, registry):
        rules = [Substitution.scripted("make", ["SUCCESS"], writes={"out": 3})]
        mission = load(self.TEXT, registry=registry, substitutions=rules)
        assert run_to_end(mission.tree) is Status.SUCCESS
        assert mission.tree.node("Consume").seen == 3

    def test_by_path_from_yaml_rules(self, registry, tmp_path):
        rules_file = tmp_path / "rules.yaml"
        rules_file.write_text("substitutions:\n  - path: 'main/Retry/*'\n    scripted: [FAILURE]\n")
        mission = load(self.TEXT, registry=registry, substitutions=load_substitutions(rules_file))
        assert run_to_end(mission.tree) is Status.FAILURE
        assert mission.tree.node("make").tick_count == 2

    def test_unknown_substitute_type_points_at_the_rule(self, registry, tmp_path):
        rules_file = tmp_path / "rules.yaml"
        rules_file.write_text("- type: Delay\n  node: ForceSucess\n")
        with pytest.raises(MissionError) as info:
            load(self.TEXT, registry=registry, substitutions=load_substitutions(rules_file))
        assert str(info.value).startswith(f"{rules_file}:1:3: substitution names unknown node type 'ForceSucess'")
        assert "did you mean 'ForceSuccess'" in str(info.value)
