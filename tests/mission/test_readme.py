"""The full example in trees/mission/README.md loads and runs (with stand-in skill nodes)."""

import re
from pathlib import Path
from typing import ClassVar

from drivers.clock import SimClock
from trees.engine import REGISTRY, Port, Status, SyncAction
from trees.mission import load_mission


class Perceive(SyncAction):
    """Stand-in."""

    def execute(self):
        return Status.SUCCESS


class ChoosePlacement(SyncAction):
    """Stand-in that writes a placement."""

    PORTS: ClassVar = (Port.output("placement", tuple),)

    def execute(self):
        self.write("placement", ("V", 0, 0))
        return Status.SUCCESS


class PlanGrasp(SyncAction):
    """Stand-in: placement in, plan out."""

    PORTS: ClassVar = (Port.input("placement", tuple), Port.output("plan", str))

    def execute(self):
        self.write("plan", f"plan for {self.read('placement')[0]}")
        return Status.SUCCESS


class Grasp(SyncAction):
    """Stand-in that needs a plan."""

    PORTS: ClassVar = (Port.input("plan", str),)

    def execute(self):
        return Status.SUCCESS if self.read("plan").startswith("plan") else Status.FAILURE


def test_readme_example_loads_and_succeeds(tmp_path):
    readme = (Path(__file__).resolve().parents[2] / "trees/mission/README.md").read_text()
    example = re.search(r"```yaml\n(mission: pick_demo.*?)```", readme, re.S).group(1)
    (tmp_path / "mission.yaml").write_text(example)
    (tmp_path / "common.yaml").write_text("subtrees: {}\n")
    registry = REGISTRY.copy()
    for cls in (Perceive, ChoosePlacement, PlanGrasp, Grasp):
        registry.register(cls, replace=True)  # the real skills may already be registered in this process
    mission = load_mission(tmp_path / "mission.yaml", registry=registry)
    assert (mission.name, mission.rate_hz, mission.timeout_s) == ("pick_demo", 20.0, 60.0)
    assert mission.world == {"figure": "cube"}
    clock = SimClock()
    mission.tree.clock = clock
    statuses = []
    for _ in range(10):
        statuses.append(mission.tree.tick())
        if statuses[-1].is_done:
            break
        clock.advance(0.05)
    assert statuses[-1] is Status.SUCCESS
    assert mission.tree.blackboard["main/Switch/pick:plan"] == "plan for V"  # local to the subtree scope
    assert mission.tree.blackboard["plan"] == "plan for V"  # pick_again uses autoremap
