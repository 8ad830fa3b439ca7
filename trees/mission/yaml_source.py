"""YAML with source positions: `yaml.safe_load` semantics, plus the line and column of every key and value.

Mappings become `LocatedDict` (a dict) and sequences `LocatedList` (a list), so later code can point an
error at the exact place. Duplicate keys, which safe_load silently collapses, are reported as errors.
"""

from __future__ import annotations

from typing import Any

import yaml

from trees.mission.errors import Location, MissionError

# Alias expansion can make a small file huge ("billion laughs"); missions are far below this.
MAX_VALUES = 100_000


class LocatedDict(dict):
    """A dict that remembers where it, each key and each value came from."""

    loc: Location
    key_locs: dict[Any, Location]
    value_locs: dict[Any, Location]

    def key_loc(self, key: Any) -> Location:
        """Where `key` is written (the mapping itself when unknown)."""
        return self.key_locs.get(key, self.loc)

    def value_loc(self, key: Any) -> Location:
        """Where the value of `key` is written (the mapping itself when unknown)."""
        return self.value_locs.get(key, self.loc)


class LocatedList(list):
    """A list that remembers where it and each item came from."""

    loc: Location
    item_locs: list[Location]

    def item_loc(self, index: int) -> Location:
        """Where item `index` is written."""
        return self.item_locs[index] if 0 <= index < len(self.item_locs) else self.loc


def location_of(value: Any, fallback: Location) -> Location:
    """The location of a LocatedDict/LocatedList, else `fallback`."""
    return getattr(value, "loc", fallback)


def _mark_location(file: str, mark: Any) -> Location:
    if mark is None:
        return Location(file, 1, 1)
    return Location(file, mark.line + 1, mark.column + 1)


def _syntax_error(file: str, exc: yaml.YAMLError, text: str) -> MissionError:
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    loc = _mark_location(file, mark)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    context = getattr(exc, "context", None)
    message = f"YAML syntax error: {problem}" + (f" ({context})" if context else "")
    if "'\\t'" in problem or _tab_at(text, mark):
        return MissionError(loc, "a tab character in YAML indentation", "a tab", "spaces for indentation")
    return MissionError(loc, message)


def _tab_at(text: str, mark: Any) -> bool:
    if mark is None:
        return False
    lines = text.splitlines()
    if not 0 <= mark.line < len(lines):
        return False
    line = lines[mark.line]
    return "\t" in line[: mark.column + 1]


def _reader_error(file: str, exc: yaml.reader.ReaderError, text: str) -> MissionError:
    before = text[: exc.position]
    line = before.count("\n") + 1
    column = exc.position - (before.rfind("\n") + 1) + 1
    return MissionError(Location(file, line, column), "a character YAML does not allow",
                        f"character #x{exc.character:04x}" if isinstance(exc.character, int) else repr(exc.character),
                        "printable text")


class _Converter:
    """Turns a composed YAML node graph into Located values, constructing scalars the safe way."""

    def __init__(self, file: str, constructor: yaml.SafeLoader) -> None:
        self.file = file
        self.constructor = constructor
        self.count = 0
        self.active: set[int] = set()

    def loc(self, node: yaml.Node) -> Location:
        return _mark_location(self.file, node.start_mark)

    def convert(self, node: yaml.Node) -> Any:
        self.count += 1
        if self.count > MAX_VALUES:
            raise MissionError(self.loc(node), "document too large (alias expansion?)",
                               f"more than {MAX_VALUES} values", "a mission file of normal size")
        if id(node) in self.active:
            raise MissionError(self.loc(node), "recursive YAML alias", "an alias inside itself", "a finite tree")
        if isinstance(node, yaml.ScalarNode):
            try:
                return self.constructor.construct_object(node, deep=True)
            except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:
                raise MissionError(self.loc(node), f"cannot read value: {str(exc).splitlines()[0]}",
                                   repr(node.value), "a valid YAML scalar") from None
        self.active.add(id(node))
        try:
            if isinstance(node, yaml.SequenceNode):
                return self._sequence(node)
            if isinstance(node, yaml.MappingNode):
                return self._mapping(node)
        finally:
            self.active.discard(id(node))
        raise MissionError(self.loc(node), "unsupported YAML node", type(node).__name__, "a scalar, list or map")

    def _sequence(self, node: yaml.SequenceNode) -> LocatedList:
        if node.tag not in ("tag:yaml.org,2002:seq",):
            raise MissionError(self.loc(node), f"unsupported YAML tag {node.tag}", node.tag, "a plain list")
        out = LocatedList()
        out.loc = self.loc(node)
        out.item_locs = []
        for item in node.value:
            out.append(self.convert(item))
            out.item_locs.append(self.loc(item))
        return out

    def _mapping(self, node: yaml.MappingNode) -> LocatedDict:
        if node.tag not in ("tag:yaml.org,2002:map",):
            raise MissionError(self.loc(node), f"unsupported YAML tag {node.tag}", node.tag, "a plain mapping")
        try:
            self.constructor.flatten_mapping(node)
        except (yaml.YAMLError, ValueError, TypeError) as exc:
            raise MissionError(self.loc(node), f"bad YAML merge: {str(exc).splitlines()[0]}") from None
        out = LocatedDict()
        out.loc = self.loc(node)
        out.key_locs = {}
        out.value_locs = {}
        for key_node, value_node in node.value:
            key = self.convert(key_node)
            key_loc = self.loc(key_node)
            try:
                hash(key)
            except TypeError:
                raise MissionError(key_loc, "a mapping key must be a plain value",
                                   type(key).__name__, "a string") from None
            if key in out:
                raise MissionError(key_loc, f"duplicate key {key!r}", f"{key!r} again",
                                   f"each key once (first at line {out.key_locs[key].line})")
            out[key] = self.convert(value_node)
            out.key_locs[key] = key_loc
            out.value_locs[key] = self.loc(value_node)
        return out


def parse_yaml(text: str, file: str) -> Any:
    """The single document in `text` as Located values (None for an empty document); raises MissionError."""
    try:
        loader = yaml.SafeLoader(text)
    except yaml.reader.ReaderError as exc:
        raise _reader_error(file, exc, text) from None
    try:
        try:
            node = loader.get_single_node()
        except yaml.reader.ReaderError as exc:
            raise _reader_error(file, exc, text) from None
        except yaml.YAMLError as exc:
            raise _syntax_error(file, exc, text) from None
        except RecursionError:
            raise MissionError(Location(file, 1, 1), "YAML nested too deeply", "", "a flatter document") from None
        if node is None:
            return None
        try:
            return _Converter(file, loader).convert(node)
        except RecursionError:
            raise MissionError(Location(file, 1, 1), "YAML nested too deeply", "", "a flatter document") from None
    finally:
        loader.dispose()
