"""Safe YAML loading that remembers where every value came from.

Tree files, robot profiles and scenarios are all read through :func:`load_yaml`. It
uses PyYAML's safe loader only (libyaml's C parser when present) and returns plain
Python data whose mappings and sequences are :class:`PosDict` / :class:`PosList`:
ordinary ``dict`` / ``list`` objects that also know the line and column of
themselves, of each key and of each value, so any later check can report
``path:line:col``.

Aliases are bounded before anything is built: a few hundred bytes of nested aliases
(a "billion laughs" file) would otherwise expand to billions of values downstream, so
a file may use at most :data:`MAX_ALIASES` aliases, which may add at most
:data:`MAX_ALIAS_VALUES` values, nested at most :data:`MAX_DEPTH` deep; a recursive
alias is refused. Each is a positioned :class:`VinumError`.

    >>> data = load_yaml_text("a:\\n  b: 1\\n", "x.yaml")
    >>> data["a"].pos_of("b")
    Position(path='x.yaml', line=2, col=6)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from vinum_bt.errors import Diagnostic, Position, VinumError

__all__ = ["PosDict", "PosList", "load_yaml", "load_yaml_text", "position_of", "read_text"]

_Composer = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

MAX_ALIASES = 1_000
"""The most aliases (``*name``) one file may use."""
MAX_ALIAS_VALUES = 100_000
"""The most values that a file's aliases may add to it when expanded."""
MAX_DEPTH = 200
"""The deepest a file's mappings and sequences may nest."""


class PosDict(dict):
    """A dict that knows where it, its keys and its values are in the source file."""

    pos: Position
    key_pos: dict[Any, Any]  # key -> Position or libyaml mark (see _position)
    value_pos: dict[Any, Any]

    def pos_of(self, key: Any) -> Position:
        """Position of the value under ``key`` (or of the mapping when absent)."""
        return _position(self.value_pos.get(key, self.pos), self.pos.path)

    def key_pos_of(self, key: Any) -> Position:
        """Position of ``key`` itself (or of the mapping when absent)."""
        return _position(self.key_pos.get(key, self.pos), self.pos.path)


class PosList(list):
    """A list that knows where it and each item are in the source file."""

    pos: Position
    item_pos: list[Any]  # Position or libyaml mark (see _position)

    def pos_of(self, index: int) -> Position:
        """Position of item ``index``."""
        return _position(self.item_pos[index], self.pos.path) if 0 <= index < len(self.item_pos) else self.pos


def _position(where: Any, path: str) -> Position:
    """A stored position: a Position already, or a libyaml mark kept as is until asked for.

    Keeping the marks and making Positions only on demand halves the cost of loading
    a large file: almost no position is ever asked for.
    """
    if isinstance(where, Position):
        return where
    return Position(path, where.line + 1, where.column + 1)


def position_of(value: Any, fallback: Position) -> Position:
    """The position of a PosDict/PosList, or ``fallback`` for anything else."""
    return getattr(value, "pos", fallback)


def _mark(path: str, node: yaml.Node) -> Position:
    return Position(path, node.start_mark.line + 1, node.start_mark.column + 1)


_MERGE = "tag:yaml.org,2002:merge"
_STR = "tag:yaml.org,2002:str"
_MAP = "tag:yaml.org,2002:map"
_SEQ = "tag:yaml.org,2002:seq"


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _check_limits(root: yaml.Node, path: str) -> None:
    """Refuse a composed graph whose aliases expand too far, recurse or nest too deep.

    One depth-first pass over the graph, each node visited once: a node met again is an
    alias, adding its whole expanded size (known by then, or it is an ancestor: a
    recursive alias). The position is that of the mapping or sequence using the alias.
    """

    def refuse(node: yaml.Node, message: str, hint: str) -> VinumError:
        return VinumError([Diagnostic(_mark(path, node), f"YAML error: {message}", hint)])

    size: dict[int, int] = {}  # id(node) -> expanded size, once finished
    on_path: set[int] = {id(root)}
    aliases = added = 0
    stack: list[list[Any]] = [[root, iter(_children(root)), 1]]  # node, children left, expanded size so far
    while stack:
        top = stack[-1]
        child = next(top[1], None)
        if child is None:
            stack.pop()
            on_path.discard(id(top[0]))
            size[id(top[0])] = top[2]
            if stack:
                stack[-1][2] += top[2]
        elif id(child) in size:
            aliases += 1
            added += size[id(child)]
            top[2] += size[id(child)]
            if aliases > MAX_ALIASES:
                raise refuse(top[0], f"more than {MAX_ALIASES} aliases in one file", "write the values out, or use fewer aliases")
            if added > MAX_ALIAS_VALUES:
                raise refuse(top[0], f"aliases expand to more than {MAX_ALIAS_VALUES} values", "write the values out, or nest fewer aliases (a 'billion laughs' file?)")
        elif id(child) in on_path:
            raise refuse(top[0], "a recursive alias (a value that contains itself)", "write the value out instead of the alias")
        elif len(stack) >= MAX_DEPTH:
            raise refuse(top[0], f"nested more than {MAX_DEPTH} deep", "flatten the structure")
        elif isinstance(child, yaml.ScalarNode):
            size[id(child)] = 1
            top[2] += 1
        else:
            on_path.add(id(child))
            stack.append([child, iter(_children(child)), 1])


class _BadScalar(yaml.constructor.ConstructorError):
    """A scalar YAML resolves to a type but its text cannot be that value (too many digits)."""


class _Builder:
    """Turn a composed YAML node graph into PosDict/PosList/scalars in one pass.

    libyaml parses and composes (in C); this pass replaces PyYAML's generic
    constructor, which is several times slower, while keeping its safe semantics:
    scalars go through the SafeConstructor's own functions for their resolved tags,
    merge keys are flattened by PyYAML, and unknown tags are refused.
    """

    def __init__(self, path: str) -> None:
        self.path = path
        self.loader = yaml.SafeLoader("")
        self.scalars = self.loader.yaml_constructors
        self.done: dict[int, Any] = {}

    def build(self, node: yaml.Node) -> Any:
        key = id(node)
        if key in self.done:  # an alias: the same object, as PyYAML gives
            return self.done[key]
        if isinstance(node, yaml.ScalarNode):
            if node.tag == _STR:
                return node.value
            construct = self.scalars.get(node.tag)
            if construct is None:
                raise yaml.constructor.ConstructorError(None, None, f"unsupported tag {node.tag}", node.start_mark)
            try:
                return construct(self.loader, node)
            except ValueError:  # e.g. an int of 5000 digits, a timestamp out of range
                raise _BadScalar(None, None, f"cannot read the value {node.value[:20]!r}... ({len(node.value)} characters)", node.start_mark) from None
        if isinstance(node, yaml.SequenceNode):
            if node.tag != _SEQ:
                raise yaml.constructor.ConstructorError(None, None, f"unsupported tag {node.tag}", node.start_mark)
            result = PosList()
            self.done[key] = result
            result.pos = _mark(self.path, node)
            result.item_pos = [child.start_mark for child in node.value]
            result.extend(self.build(child) for child in node.value)
            return result
        if node.tag != _MAP or not isinstance(node, yaml.MappingNode):
            raise yaml.constructor.ConstructorError(None, None, f"unsupported tag {node.tag}", node.start_mark)
        merged = 0  # flatten_mapping puts the merged pairs first; the mapping's own keys override them
        if any(k.tag == _MERGE for k, _ in node.value):
            own = sum(1 for k, _ in node.value if k.tag != _MERGE)
            self.loader.flatten_mapping(node)
            merged = len(node.value) - own
        own_keys: set[Any] = set()
        mapping = PosDict()
        self.done[key] = mapping
        mapping.pos = _mark(self.path, node)
        mapping.key_pos = {}
        mapping.value_pos = {}
        for index, (key_node, value_node) in enumerate(node.value):
            k = self.build(key_node)
            try:
                hash(k)
            except TypeError:
                raise yaml.constructor.ConstructorError("while constructing a mapping", node.start_mark, "found an unhashable key", key_node.start_mark) from None
            if index >= merged:
                if k in own_keys:
                    raise yaml.constructor.ConstructorError("while constructing a mapping", node.start_mark, f"found duplicate key '{k}'", key_node.start_mark)
                own_keys.add(k)
            mapping[k] = self.build(value_node)
            mapping.key_pos[k] = key_node.start_mark
            mapping.value_pos[k] = value_node.start_mark
        return mapping


def load_yaml_text(text: str, path: str = "<string>") -> Any:
    """Parse YAML ``text`` safely; syntax errors become a positioned :class:`VinumError`."""
    try:
        node = yaml.compose(text, Loader=_Composer)
        if node is None:
            return None
        _check_limits(node, path)
        return _Builder(path).build(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = Position(path, mark.line + 1, mark.column + 1) if mark else Position(path)
        problem = exc.problem or exc.context or "invalid YAML"
        if isinstance(exc, _BadScalar):
            raise VinumError([Diagnostic(where, problem, "a number has at most 12 digits; quote text that only looks like one")]) from None
        if isinstance(exc, yaml.constructor.ConstructorError):
            raise VinumError([Diagnostic(where, f"YAML error: {problem}", "only plain YAML data is allowed: no tags, unique keys")]) from None
        raise VinumError([Diagnostic(where, f"YAML syntax error: {problem}", "check indentation and quoting")]) from None
    except yaml.YAMLError as exc:
        raise VinumError([Diagnostic(Position(path), f"YAML error: {exc}")]) from None


def read_text(path: str | Path) -> str:
    """A user file's text; a missing or unreadable file is a :class:`VinumError`."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise VinumError(f"file not found: {p}", where=Position(str(p)), hint="check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise VinumError(f"cannot read {p}: {exc}", where=Position(str(p))) from None


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file; a missing or unreadable file is a :class:`VinumError`."""
    return load_yaml_text(read_text(path), str(path))
