"""Load a YAML mission into a `Mission`: the built tree, its rate and clock, and the opaque sections.

Every problem is one `MissionError` with file:line:column; see trees/mission/README.md for the format.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from trees.engine import REGISTRY, BehaviorTree, Blackboard, Node, NodeRegistry, NodeType
from trees.engine.decorators import SubTree
from trees.engine.node import ControlNode, Decorator, child_count_text
from trees.engine.schema import NodeConfigError, Param, ParamError, type_label
from trees.engine.tree import unique_child_names
from trees.mission.errors import Location, MissionError
from trees.mission.substitution import Substitution, first_match
from trees.mission.yaml_source import LocatedDict, LocatedList, parse_yaml

# Sections later issues own; the loader keeps them as parsed (dicts/lists with source positions).
RESERVED_SECTIONS: tuple[str, ...] = (
    "driver", "world", "target", "policy", "log", "faults", "calibration", "operator", "speech", "trial",
)
MISSION_KEYS: tuple[str, ...] = (
    "mission", "description", "rate_hz", "clock", "timeout_s", "blackboard", "include", "subtrees", "tree",
)
INCLUDE_KEYS: tuple[str, ...] = ("description", "include", "subtrees")
NODE_FIELDS: tuple[str, ...] = ("name", "remap", "children", "child")
SUBTREE_FIELDS: tuple[str, ...] = ("ref", "name", "remap", "autoremap")
MAX_NODES = 20_000
MAX_DEPTH = 120
MAX_RATE_HZ = 10_000.0

ClockKind = Literal["sim", "wall"]
SectionValidator = Callable[[Any, "Mission"], None]
# name -> validator; packages that own a reserved section may add one (raise MissionError via error_at).
SECTION_VALIDATORS: dict[str, SectionValidator] = {}


def error_at(container: Any, key: Any, message: str, found: str = "", expected: str = "") -> MissionError:
    """A MissionError located at `container[key]` (a LocatedDict key or LocatedList index)."""
    if isinstance(container, LocatedDict):
        loc = container.value_loc(key)
    elif isinstance(container, LocatedList) and isinstance(key, int):
        loc = container.item_loc(key)
    else:
        loc = getattr(container, "loc", Location("<mission>"))
    return MissionError(loc, message, found, expected)


def _suggest(word: str, options: Sequence[str]) -> str:
    close = difflib.get_close_matches(word, list(options), n=3, cutoff=0.6)
    if not close:
        lower = {o.lower(): o for o in options}
        close = [lower[c] for c in difflib.get_close_matches(word.lower(), list(lower), n=3, cutoff=0.6)]
    return f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""


def _found(value: Any) -> str:
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:37] + '...'}"


@dataclass
class Mission:
    """A loaded mission: the tree, how to tick it, and the sections later parts of the system read."""

    name: str
    path: str
    tree: BehaviorTree
    rate_hz: float = 10.0
    clock: ClockKind = "sim"
    timeout_s: float | None = None
    description: str = ""
    sections: dict[str, Any] = field(default_factory=dict)
    node_locations: dict[int, Location] = field(default_factory=dict)
    substituted: dict[str, Substitution] = field(default_factory=dict)

    def section(self, name: str) -> Any:
        """A reserved section as written (a dict or list with line numbers), or an empty dict if absent."""
        if name not in RESERVED_SECTIONS:
            raise KeyError(f"'{name}' is not a reserved mission section ({', '.join(RESERVED_SECTIONS)})")
        value = self.sections.get(name)
        if value is None:
            empty = LocatedDict()
            empty.loc, empty.key_locs, empty.value_locs = Location(self.path), {}, {}
            return empty
        return value

    @property
    def driver(self) -> Any:
        """The `driver:` section."""
        return self.section("driver")

    @property
    def world(self) -> Any:
        """The `world:` section."""
        return self.section("world")

    @property
    def policy(self) -> Any:
        """The `policy:` section."""
        return self.section("policy")

    @property
    def log(self) -> Any:
        """The `log:` section."""
        return self.section("log")

    @property
    def faults(self) -> Any:
        """The `faults:` section."""
        return self.section("faults")

    def location_of(self, node: Node | int) -> Location:
        """Where a node of the tree is written in the mission file(s)."""
        node_id = node if isinstance(node, int) else node.id
        return self.node_locations.get(node_id, Location(self.path))


@dataclass
class _Header:
    """A node spec split into its type, fields and locations, before it is built."""

    type_name: str
    fields: LocatedDict
    loc: Location
    explicit_name: str | None


@dataclass
class _Definition:
    """A subtree definition: its root spec and where it is written."""

    spec: Any
    loc: Location


class _Loader:
    """One load: the registry, substitution rules, the subtree definitions and the node locations."""

    def __init__(self, registry: NodeRegistry, substitutions: Sequence[Substitution]) -> None:
        self.registry = registry
        self.rules = list(substitutions)
        self.subtrees: dict[str, _Definition] = {}
        self.locations: dict[int, Location] = {}
        self.remap_locations: dict[tuple[int, str], Location] = {}
        self.substituted: dict[int, Substitution] = {}
        self.node_count = 0

    # -- files and top level -------------------------------------------------------------------------
    def read(self, path: Path, loc: Location) -> tuple[str, Any]:
        file = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise MissionError(loc, f"file not found: {file}", file, "an existing mission file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise MissionError(loc, f"cannot read {file}: {exc}") from None
        return file, parse_yaml(text, file)

    def check_keys(self, data: LocatedDict, allowed: Sequence[str], what: str) -> None:
        for key in data:
            if not isinstance(key, str) or key not in allowed:
                hint = _suggest(key, allowed) if isinstance(key, str) else ""
                raise MissionError(data.key_loc(key), f"unknown {what} key {key!r}{hint}", repr(key),
                                   "one of " + ", ".join(allowed))

    def add_subtrees(self, data: LocatedDict, file: str) -> None:
        defs = data.get("subtrees")
        if defs is None:
            return
        if not isinstance(defs, LocatedDict):
            raise error_at(data, "subtrees", "'subtrees' must map names to trees", _found(defs),
                           "Name: {Sequence: {children: [...]}}")
        for name, spec in defs.items():
            loc = defs.key_loc(name)
            if not isinstance(name, str) or not name.strip():
                raise MissionError(loc, "a subtree name must be a non-empty string", repr(name), "a name")
            if name in self.subtrees:
                first = self.subtrees[name].loc
                raise MissionError(loc, f"subtree {name!r} is defined twice", f"a second {name!r}",
                                   f"one definition (the first is at {first})")
            if name in self.registry:
                raise MissionError(loc, f"subtree name {name!r} is also a node type", repr(name),
                                   "a name that is not a registered node type")
            self.subtrees[name] = _Definition(spec, loc)

    def includes(self, data: LocatedDict, path: Path, stack: tuple[Path, ...]) -> None:
        if "include" not in data:
            return
        value = data["include"]
        items = [value] if isinstance(value, str) else value
        if not isinstance(items, list) or not all(isinstance(i, str) and i for i in items):
            raise error_at(data, "include", "'include' must list file names", _found(value),
                           "a file name or a list of file names")
        for index, item in enumerate(items):
            loc = value.item_loc(index) if isinstance(value, LocatedList) else data.value_loc("include")
            target = (path.parent / item).resolve()
            if target in stack:
                chain = " -> ".join(p.name for p in (*stack, target))
                raise MissionError(loc, f"cyclic include: {chain}", item, "includes without a cycle")
            file, included = self.read(target, loc)
            if included is None:
                continue
            if not isinstance(included, LocatedDict):
                raise MissionError(Location(file, 1, 1), "an included file must be a mapping",
                                   _found(included), "subtrees: {...}")
            self.check_keys(included, INCLUDE_KEYS, "included-file")
            self.includes(included, target, (*stack, target))
            self.add_subtrees(included, file)

    # -- nodes ---------------------------------------------------------------------------------------
    def header(self, spec: Any, loc: Location) -> _Header:
        empty = LocatedDict()
        empty.loc, empty.key_locs, empty.value_locs = loc, {}, {}
        if isinstance(spec, str) and spec:
            return _Header(spec, empty, loc, None)
        if not isinstance(spec, LocatedDict) or len(spec) != 1:
            found = f"a mapping with {len(spec)} keys" if isinstance(spec, dict) else _found(spec)
            raise MissionError(getattr(spec, "loc", loc), "a node is written as 'Type: {fields}' or 'Type'",
                               found, "one node type as the only key")
        (type_name, fields), = spec.items()
        type_loc = spec.key_loc(type_name)
        if not isinstance(type_name, str) or not type_name:
            raise MissionError(type_loc, "a node type must be a name", _found(type_name), "a node type name")
        if fields is None:
            fields = empty
            fields.loc = type_loc
        elif not isinstance(fields, LocatedDict):
            raise MissionError(spec.value_loc(type_name), f"the fields of {type_name} must be a mapping",
                               _found(fields), "name:, parameters, children:/child:")
        name = fields.get("name")
        if "name" in fields and (not isinstance(name, str) or not name.strip() or "/" in name):
            raise MissionError(fields.value_loc("name"), "a node name must be a non-empty string without '/'",
                               _found(name), "a name like 'pick_piece'")
        return _Header(type_name, fields, type_loc, name)

    def node_type(self, header: _Header) -> NodeType | None:
        if header.type_name == "SubTree" or header.type_name in self.subtrees:
            return None
        if header.type_name not in self.registry:
            hint = _suggest(header.type_name, [*self.registry.names(), *self.subtrees])
            raise MissionError(header.loc, f"unknown node type {header.type_name!r}{hint}",
                               repr(header.type_name), "a registered node type or a subtree name")
        return self.registry.get(header.type_name)

    def default_name(self, header: _Header) -> str:
        if header.explicit_name:
            return header.explicit_name
        if header.type_name == "SubTree":
            ref = header.fields.get("ref")
            return ref if isinstance(ref, str) and ref and "/" not in ref else "SubTree"
        return header.type_name

    def build_children(self, specs: Sequence[Any], locs: Sequence[Location], parent_path: str,
                       ctx: _Context) -> list[Node]:
        headers = [self.header(spec, loc) for spec, loc in zip(specs, locs, strict=True)]
        names = unique_child_names(self.default_name(h) for h in headers)
        return [self.build(h, name, f"{parent_path}/{name}", ctx) for h, name in zip(headers, names, strict=True)]

    def build(self, header: _Header, name: str, path: str, ctx: _Context) -> Node:
        self.node_count += 1
        if self.node_count > MAX_NODES:
            raise MissionError(header.loc, "tree too large", f"more than {MAX_NODES} nodes", "a smaller tree")
        if ctx.depth > MAX_DEPTH:
            raise MissionError(header.loc, "tree nested too deeply", f"depth {ctx.depth}",
                               f"at most {MAX_DEPTH} levels")
        if header.explicit_name is not None:
            if header.explicit_name in ctx.names:
                raise MissionError(header.fields.value_loc("name"), f"duplicate node name {header.explicit_name!r}",
                                   f"{header.explicit_name!r} again",
                                   f"unique names (first at {ctx.names[header.explicit_name]})")
            ctx.names[header.explicit_name] = header.fields.value_loc("name")
        node_type = self.node_type(header)
        type_name = node_type.name if node_type is not None else "SubTree"
        rule = first_match(self.rules, name, path, type_name)
        if rule is not None:
            node = self.build_substitute(header, node_type, rule, name, path, ctx)
        elif node_type is None:
            node = self.build_subtree(header, name, path, ctx)
        else:
            node = self.build_node(header, node_type, name, path, ctx)
        self.locations[id(node)] = header.loc
        return node

    def check_fields(self, header: _Header, node_type: NodeType) -> dict[str, Any]:
        fields = header.fields
        schema = {p.name: p for p in node_type.params}
        allowed = [*NODE_FIELDS, *schema]
        params: dict[str, Any] = {}
        for key, value in fields.items():
            if key in NODE_FIELDS:
                continue
            if not isinstance(key, str) or key not in schema:
                hint = _suggest(key, allowed) if isinstance(key, str) else ""
                expected = ", ".join(schema) if schema else "no parameters"
                raise MissionError(fields.key_loc(key), f"{node_type.name} has no parameter {key!r}{hint}",
                                   repr(key), f"parameters: {expected}; fields: {', '.join(NODE_FIELDS)}")
            params[key] = self.coerce(schema[key], value, fields.value_loc(key), node_type.name)
        for param in node_type.params:
            if param.required and param.name not in params:
                raise MissionError(header.loc, f"{node_type.name} needs parameter {param.name!r}",
                                   "nothing", _param_text(param))
        return params

    def coerce(self, param: Param, value: Any, loc: Location, type_name: str) -> Any:
        try:
            return param.coerce(value)
        except ParamError as exc:
            raise MissionError(loc, f"{type_name}: {exc}", exc.found, exc.expected) from None

    def child_specs(self, header: _Header, kind_of: type[Node]) -> tuple[list[Any], list[Location]]:
        fields = header.fields
        label = header.type_name
        takes_children = issubclass(kind_of, ControlNode)
        if not takes_children:
            for key in ("children", "child"):
                if key in fields:
                    raise MissionError(fields.key_loc(key), f"{label} is a leaf and takes no children",
                                       f"'{key}'", "no children")
            return [], []
        is_decorator = issubclass(kind_of, Decorator)
        if "child" in fields and "children" in fields:
            raise MissionError(fields.key_loc("child"), f"{label} has both 'child' and 'children'",
                               "both", "'child' for a decorator, 'children' for a control node")
        if "child" in fields:
            if not is_decorator:
                raise MissionError(fields.key_loc("child"), f"{label} is a control node: use 'children'",
                                   "'child'", "'children: [...]'")
            return [fields["child"]], [fields.value_loc("child")]
        if "children" not in fields:
            want = "'child: NODE'" if is_decorator else "'children: [...]'"
            raise MissionError(header.loc, f"{label} needs {'a child' if is_decorator else 'children'}",
                               "none", want)
        children = fields["children"]
        if not isinstance(children, LocatedList):
            raise MissionError(fields.value_loc("children"), f"'children' of {label} must be a list",
                               _found(children), "a list of nodes")
        low, high = kind_of.min_children, kind_of.max_children
        if len(children) < low or (high is not None and len(children) > high):
            raise MissionError(fields.value_loc("children"), f"{label} has the wrong number of children",
                               f"{len(children)}", child_count_text(low, high))
        return list(children), [children.item_loc(i) for i in range(len(children))]

    def check_remap(self, header: _Header, node_type: NodeType | None, free: bool) -> dict[str, str]:
        fields = header.fields
        if "remap" not in fields:
            return {}
        remap = fields["remap"]
        if not isinstance(remap, LocatedDict):
            raise MissionError(fields.value_loc("remap"), "'remap' must map ports to blackboard entries",
                               _found(remap), "port: entry")
        ports = [p.name for p in node_type.ports] if node_type is not None else []
        for key, value in remap.items():
            if not isinstance(key, str) or (not free and key not in ports):
                hint = _suggest(key, ports) if isinstance(key, str) else ""
                raise MissionError(remap.key_loc(key), f"{header.type_name} has no port {key!r}{hint}",
                                   repr(key), "ports: " + (", ".join(ports) or "none"))
            if not isinstance(value, str) or not value.strip() or value == "@":
                raise MissionError(remap.value_loc(key), f"remap of {key!r} must name a blackboard entry",
                                   _found(value), "an entry name (prefix @ for the root scope)")
        return dict(remap)

    def construct(self, node_type: NodeType, header: _Header, name: str, params: Mapping[str, Any],
                  remap: Mapping[str, str], children: Sequence[Node], loc: Location) -> Node:
        try:
            return node_type.build(name, params, remap, children)
        except (NodeConfigError, ValueError, TypeError) as exc:
            raise MissionError(loc, f"{header.type_name}: {exc}") from None

    def build_node(self, header: _Header, node_type: NodeType, name: str, path: str, ctx: _Context) -> Node:
        params = self.check_fields(header, node_type)
        remap = self.check_remap(header, node_type, node_type.cls.free_remap)
        specs, locs = self.child_specs(header, node_type.cls)
        children = self.build_children(specs, locs, path, ctx.deeper())
        node = self.construct(node_type, header, name, params, remap, children, header.loc)
        self.record_remap_locations(node, header)
        return node

    def record_remap_locations(self, node: Node, header: _Header) -> None:
        remap = header.fields.get("remap")
        if isinstance(remap, LocatedDict):
            for key in remap:
                self.remap_locations[(id(node), key)] = remap.value_loc(key)

    def build_subtree(self, header: _Header, name: str, path: str, ctx: _Context) -> Node:
        fields = header.fields
        if header.type_name == "SubTree":
            for key in fields:
                if key not in SUBTREE_FIELDS:
                    hint = _suggest(key, SUBTREE_FIELDS) if isinstance(key, str) else ""
                    raise MissionError(fields.key_loc(key), f"SubTree has no field {key!r}{hint}", repr(key),
                                       ", ".join(SUBTREE_FIELDS))
            ref = fields.get("ref")
            if not isinstance(ref, str) or not ref:
                raise MissionError(fields.value_loc("ref") if "ref" in fields else header.loc,
                                   "SubTree needs 'ref: NAME'", _found(ref), "the name of a defined subtree")
            ref_loc = fields.value_loc("ref")
        else:
            ref, ref_loc = header.type_name, header.loc
            for key in fields:
                if key not in SUBTREE_FIELDS or key == "ref":
                    raise MissionError(fields.key_loc(key), f"subtree {ref!r} has no field {key!r}", repr(key),
                                       "name, remap, autoremap")
        if ref not in self.subtrees:
            hint = _suggest(ref, list(self.subtrees))
            raise MissionError(ref_loc, f"unknown subtree {ref!r}{hint}", repr(ref),
                               "one of: " + (", ".join(self.subtrees) or "(no subtrees defined)"))
        if ref in ctx.refs:
            chain = " -> ".join((*ctx.refs, ref))
            raise MissionError(ref_loc, f"cyclic subtree reference: {chain}", repr(ref), "subtrees without a cycle")
        autoremap = fields.get("autoremap", False)
        if not isinstance(autoremap, bool):
            raise MissionError(fields.value_loc("autoremap"), "'autoremap' must be true or false",
                               _found(autoremap), "a boolean")
        remap = self.check_remap(header, None, free=True)
        definition = self.subtrees[ref]
        inner = _Context(names={}, refs=(*ctx.refs, ref), depth=ctx.depth + 1)
        child_header = self.header(definition.spec, definition.loc)
        child_name = self.default_name(child_header)
        child = self.build(child_header, child_name, f"{path}/{child_name}", inner)
        node = SubTree(child, name, remap=remap, autoremap=autoremap)
        self.record_remap_locations(node, header)
        return node

    def build_substitute(self, header: _Header, original: NodeType | None, rule: Substitution, name: str,
                         path: str, ctx: _Context) -> Node:
        rule_loc = rule.source or header.loc
        if rule.node not in self.registry:
            hint = _suggest(rule.node, self.registry.names())
            raise MissionError(rule_loc, f"substitution names unknown node type {rule.node!r}{hint}",
                               repr(rule.node), "a registered node type")
        replacement = self.registry.get(rule.node)
        remap: dict[str, str] = {}
        extra: tuple = ()
        if original is not None:
            remap = self.check_remap(header, original, original.cls.free_remap)
            extra = tuple(p for p in original.ports if p.writes)
        children: list[Node] = []
        if issubclass(replacement.cls, ControlNode):
            source_cls = original.cls if original is not None else SubTree
            specs, locs = self.child_specs(header, source_cls)
            children = self.build_children(specs, locs, path, ctx.deeper())
        params = {}
        schema = {p.name: p for p in replacement.params}
        for key, value in rule.params.items():
            if key not in schema:
                raise MissionError(rule_loc, f"substitute {rule.node} has no parameter {key!r}", repr(key),
                                   ", ".join(schema) or "no parameters")
            params[key] = self.coerce(schema[key], value, rule_loc, rule.node)
        if not replacement.cls.free_remap:
            ports = {p.name for p in replacement.ports}
            remap = {k: v for k, v in remap.items() if k in ports}
        node = self.construct(replacement, header, name, params, remap, children, rule_loc)
        if original is not None:
            own = {p.name for p in node.declared_ports()}
            node.extra_ports = tuple(p for p in extra if p.name not in own)
            self.record_remap_locations(node, header)
        self.substituted[id(node)] = rule
        return node


@dataclass
class _Context:
    """Per-definition state while building: explicit names seen, the subtree reference chain, depth."""

    names: dict[str, Location]
    refs: tuple[str, ...] = ()
    depth: int = 0

    def deeper(self) -> _Context:
        return _Context(self.names, self.refs, self.depth + 1)


def _param_text(param: Param) -> str:
    text = type_label(param.type) + (f" ({param.unit})" if param.unit else "")
    return f"{param.name}: {text}" + (f" - {param.doc}" if param.doc else "")


def _number(data: LocatedDict, key: str, default: float | None, low: float, high: float) -> float | None:
    if key not in data or data[key] is None:
        return default
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low < value <= high:
        raise error_at(data, key, f"'{key}' must be a number in ({low:g}, {high:g}]", _found(value),
                       f"a number above {low:g}")
    return float(value)


def load_mission(
    path: str | Path,
    *,
    provided: Mapping[str, Any] | None = None,
    substitutions: Sequence[Substitution] = (),
    registry: NodeRegistry | None = None,
) -> Mission:
    """Load and check a mission file. `provided` maps entries kept up to date from outside (world-model
    sections) to their types; `substitutions` replace chosen nodes. Raises MissionError on any problem."""
    path = Path(path)
    loader = _Loader(registry if registry is not None else REGISTRY, substitutions)
    file, data = loader.read(path, Location(str(path)))
    return _load(loader, data, file, path.resolve(), dict(provided or {}))


def load_mission_text(
    text: str,
    *,
    file: str = "<mission>",
    base_dir: str | Path = ".",
    provided: Mapping[str, Any] | None = None,
    substitutions: Sequence[Substitution] = (),
    registry: NodeRegistry | None = None,
) -> Mission:
    """Like `load_mission`, from a string; includes are resolved relative to `base_dir`."""
    loader = _Loader(registry if registry is not None else REGISTRY, substitutions)
    data = parse_yaml(text, file)
    return _load(loader, data, file, (Path(base_dir) / "__mission__.yaml").resolve(), dict(provided or {}))


def _load(loader: _Loader, data: Any, file: str, path: Path, provided: dict[str, Any]) -> Mission:
    if not isinstance(data, LocatedDict):
        raise MissionError(getattr(data, "loc", Location(file, 1, 1)), "a mission must be a YAML mapping",
                           _found(data), "mission:, rate_hz:, tree: ...")
    loader.check_keys(data, (*MISSION_KEYS, *RESERVED_SECTIONS), "mission")
    if "tree" not in data:
        raise MissionError(data.loc, "the mission has no 'tree'", "no tree", "tree: {Sequence: {...}}")
    name = data.get("mission", Path(file).stem)
    if not isinstance(name, str) or not name.strip():
        raise error_at(data, "mission", "'mission' must be a name", _found(name), "a string")
    description = data.get("description", "") or ""
    if not isinstance(description, str):
        raise error_at(data, "description", "'description' must be text", _found(description), "a string")
    rate_hz = _number(data, "rate_hz", 10.0, 0.0, MAX_RATE_HZ)
    timeout_s = _number(data, "timeout_s", None, 0.0, float("inf"))
    clock = data.get("clock", "sim")
    if clock not in ("sim", "wall"):
        raise error_at(data, "clock", "'clock' must be sim or wall", _found(clock), "sim | wall")
    initial = data.get("blackboard") or {}
    if not isinstance(initial, dict) or not all(isinstance(k, str) and k for k in initial):
        raise error_at(data, "blackboard", "'blackboard' must map entry names to values", _found(initial),
                       "entry: value")
    loader.includes(data, path, (path,))
    loader.add_subtrees(data, file)
    header = loader.header(data["tree"], data.value_loc("tree"))
    root_name = loader.default_name(header)
    root = loader.build(header, root_name, root_name, _Context(names={}))
    tree = BehaviorTree(root, blackboard=Blackboard(dict(initial)), global_keys=provided, name=name)
    locations = {node.id: loader.locations.get(id(node), data.value_loc("tree")) for node in tree}
    problems = tree.check_blackboard(provided)
    if problems:
        problem = problems[0]
        node = problem.node
        loc = loader.remap_locations.get((id(node), problem.port), locations[node.id])
        written = sorted({k for n in tree for k in n._out_keys.values()} | set(provided) | set(initial))
        hint = _suggest(problem.key, written)
        raise MissionError(
            loc,
            f"{node.type_name} '{node.path}' reads '{problem.key}' (port '{problem.port}'), but "
            f"{problem.message}{hint}",
            f"entries written or provided: {', '.join(written) or 'none'}",
            "a node that writes it, a 'blackboard:' entry, or an entry the runner provides",
        )
    mission = Mission(
        name=name,
        path=file,
        tree=tree,
        rate_hz=float(rate_hz or 10.0),
        clock=clock,
        timeout_s=timeout_s,
        description=description,
        sections={key: data[key] for key in RESERVED_SECTIONS if key in data},
        node_locations=locations,
        substituted={node.path: loader.substituted[id(node)] for node in tree if id(node) in loader.substituted},
    )
    for section, validate in SECTION_VALIDATORS.items():
        if section in mission.sections:
            validate(mission.sections[section], mission)
    return mission
