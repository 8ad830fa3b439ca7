"""YAML missions: load a mission file into a ready `BehaviorTree` with its rate, clock and sections.

    from trees.mission import load_mission, Substitution
    mission = load_mission("trees/missions/demo.yaml",
                           substitutions=[Substitution.scripted("flaky*", ["FAILURE"])])
    mission.tree.tick(); mission.tree.status_of("flaky")
"""

from trees.mission.errors import Location, MissionError
from trees.mission.loader import (
    RESERVED_SECTIONS,
    SECTION_VALIDATORS,
    Mission,
    error_at,
    load_mission,
    load_mission_text,
)
from trees.mission.substitution import Substitution, load_substitutions, parse_substitutions
from trees.mission.yaml_source import LocatedDict, LocatedList, parse_yaml

__all__ = [
    "RESERVED_SECTIONS", "SECTION_VALIDATORS", "LocatedDict", "LocatedList", "Location", "Mission",
    "MissionError", "Substitution", "error_at", "load_mission", "load_mission_text", "load_substitutions",
    "parse_substitutions", "parse_yaml",
]
