"""Node substitution (as BehaviorTree.CPP has): replace chosen nodes at load time without editing the mission.

A rule matches nodes by name, path or type with a glob pattern and replaces each with a scripted leaf
or another node type. Rules come from code (`Substitution(...)`) or a YAML file::

    substitutions:
      - name: "grasp*"              # or path: "demo/pick/*", or type: "PlanGrasp"
        scripted: [RUNNING, FAILURE] # shorthand for node: Scripted, params: {statuses: [...]}
        after: hold                  # optional: hold (default) or repeat
      - type: Delay
        node: AlwaysSuccess
        params: {}
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from trees.mission.errors import Location, MissionError
from trees.mission.yaml_source import LocatedDict, LocatedList, parse_yaml

MatchBy = Literal["name", "path", "type"]
_MATCH_KEYS: tuple[MatchBy, ...] = ("name", "path", "type")
_RULE_KEYS = (*_MATCH_KEYS, "scripted", "after", "node", "params")


@dataclass(frozen=True)
class Substitution:
    """Replace every node whose `by` (name, path or type) matches the glob `pattern` by node type `node`."""

    pattern: str
    by: MatchBy = "name"
    node: str = "Scripted"
    params: Mapping[str, Any] = field(default_factory=dict)
    source: Location | None = None

    @classmethod
    def scripted(
        cls,
        pattern: str,
        statuses: Sequence[str],
        *,
        by: MatchBy = "name",
        after: str = "hold",
        writes: Mapping[str, Any] | None = None,
    ) -> Substitution:
        """A rule that replaces matching nodes by a scripted leaf with these statuses."""
        params: dict[str, Any] = {"statuses": list(statuses), "after": after}
        if writes:
            params["writes"] = dict(writes)
        return cls(pattern, by, "Scripted", params)

    def matches(self, name: str, path: str, type_name: str) -> bool:
        """True when this rule applies to a node with this name, path and type."""
        subject = {"name": name, "path": path, "type": type_name}[self.by]
        return fnmatch.fnmatchcase(subject, self.pattern)


def first_match(rules: Sequence[Substitution], name: str, path: str, type_name: str) -> Substitution | None:
    """The first rule that applies, or None."""
    for rule in rules:
        if rule.matches(name, path, type_name):
            return rule
    return None


def parse_substitutions(data: Any, file: str) -> list[Substitution]:
    """Rules from parsed YAML: a list of rules, or a mapping with a `substitutions:` list."""
    here = Location(file, 1, 1)
    if isinstance(data, LocatedDict):
        unknown = [k for k in data if k != "substitutions"]
        if unknown:
            raise MissionError(data.key_loc(unknown[0]), f"unknown key {unknown[0]!r} in substitution rules",
                               repr(unknown[0]), "'substitutions'")
        data = data.get("substitutions")
        here = data.loc if isinstance(data, LocatedList) else here
    if not isinstance(data, LocatedList):
        raise MissionError(here, "substitution rules must be a list", type(data).__name__, "a list of rules")
    rules = []
    for index, rule in enumerate(data):
        loc = data.item_loc(index)
        if not isinstance(rule, LocatedDict):
            raise MissionError(loc, "a substitution rule must be a mapping", type(rule).__name__,
                               "name/path/type: PATTERN with scripted: [...] or node: TYPE")
        rules.append(_parse_rule(rule))
    return rules


def _parse_rule(rule: LocatedDict) -> Substitution:
    for key in rule:
        if key not in _RULE_KEYS:
            raise MissionError(rule.key_loc(key), f"unknown key {key!r} in a substitution rule", repr(key),
                               ", ".join(_RULE_KEYS))
    by_keys = [k for k in _MATCH_KEYS if k in rule]
    if len(by_keys) != 1:
        raise MissionError(rule.loc, "a substitution rule needs exactly one of name, path, type",
                           ", ".join(by_keys) or "none", "one of name, path, type")
    by = by_keys[0]
    pattern = rule[by]
    if not isinstance(pattern, str) or not pattern:
        raise MissionError(rule.value_loc(by), f"'{by}' must be a glob pattern", repr(pattern), "a string")
    if ("scripted" in rule) == ("node" in rule):
        raise MissionError(rule.loc, "a substitution rule needs exactly one of scripted, node",
                           "both" if "scripted" in rule else "neither", "scripted: [...] or node: TYPE")
    if "scripted" in rule:
        if "params" in rule:
            raise MissionError(rule.key_loc("params"), "'params' goes with node:, not scripted:", "params",
                               "scripted: [...] (and after:)")
        statuses = rule["scripted"]
        if not isinstance(statuses, list) or not statuses or not all(isinstance(s, str) for s in statuses):
            raise MissionError(rule.value_loc("scripted"), "'scripted' must list statuses", repr(statuses),
                               "e.g. [RUNNING, FAILURE]")
        params: dict[str, Any] = {"statuses": list(statuses)}
        if "after" in rule:
            params["after"] = rule["after"]
        return Substitution(pattern, by, "Scripted", params, rule.key_loc(by))
    if "after" in rule:
        raise MissionError(rule.key_loc("after"), "'after' goes with scripted:", "after", "scripted: [...]")
    node = rule["node"]
    if not isinstance(node, str) or not node:
        raise MissionError(rule.value_loc("node"), "'node' must be a node type name", repr(node), "a type name")
    params = rule.get("params") or {}
    if not isinstance(params, dict):
        raise MissionError(rule.value_loc("params"), "'params' must be a mapping", type(params).__name__,
                           "a mapping of parameter values")
    return Substitution(pattern, by, node, dict(params), rule.key_loc(by))


def load_substitutions(path: str | Path) -> list[Substitution]:
    """Rules from a YAML file; raises MissionError with file:line:column on any problem."""
    file = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(Location(file), f"cannot read substitution rules: {exc}") from None
    return parse_substitutions(parse_yaml(text, file), file)
