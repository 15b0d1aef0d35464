"""Safe YAML loading that remembers where every value came from.

Tree files, robot profiles and scenarios are all read through :func:`load_yaml`. It
uses PyYAML's safe loader only (libyaml's C parser when present) and returns plain
Python data whose mappings and sequences are :class:`PosDict` / :class:`PosList`:
ordinary ``dict`` / ``list`` objects that also know the line and column of
themselves, of each key and of each value, so any later check can report
``path:line:col``.

    >>> data = load_yaml_text("a:\\n  b: 1\\n", "x.yaml")
    >>> data["a"].pos_of("b")
    Position(path='x.yaml', line=2, col=6)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from vinum_bt.errors import Diagnostic, Position, VinumError

__all__ = ["PosDict", "PosList", "load_yaml", "load_yaml_text", "position_of"]

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class PosDict(dict):
    """A dict that knows where it, its keys and its values are in the source file."""

    pos: Position
    key_pos: dict[Any, Position]
    value_pos: dict[Any, Position]

    def pos_of(self, key: Any) -> Position:
        """Position of the value under ``key`` (or of the mapping when absent)."""
        return self.value_pos.get(key, self.pos)

    def key_pos_of(self, key: Any) -> Position:
        """Position of ``key`` itself (or of the mapping when absent)."""
        return self.key_pos.get(key, self.pos)


class PosList(list):
    """A list that knows where it and each item are in the source file."""

    pos: Position
    item_pos: list[Position]

    def pos_of(self, index: int) -> Position:
        """Position of item ``index``."""
        return self.item_pos[index] if 0 <= index < len(self.item_pos) else self.pos


def position_of(value: Any, fallback: Position) -> Position:
    """The position of a PosDict/PosList, or ``fallback`` for anything else."""
    return getattr(value, "pos", fallback)


def _mark(path: str, node: yaml.Node) -> Position:
    return Position(path, node.start_mark.line + 1, node.start_mark.column + 1)


class _Loader(_Base):  # type: ignore[misc, valid-type]
    source_path = "<string>"

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> PosDict:  # type: ignore[override]
        if not isinstance(node, yaml.MappingNode):
            raise yaml.constructor.ConstructorError(None, None, "expected a mapping", node.start_mark)
        self.flatten_mapping(node)
        result = PosDict()
        result.pos = _mark(self.source_path, node)
        result.key_pos = {}
        result.value_pos = {}
        for key_node, value_node in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, "found an unhashable key", key_node.start_mark
                ) from None
            if key in result:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, f"found duplicate key '{key}'", key_node.start_mark
                )
            result[key] = self.construct_object(value_node, deep=True)
            result.key_pos[key] = _mark(self.source_path, key_node)
            result.value_pos[key] = _mark(self.source_path, value_node)
        return result

    def construct_sequence(self, node: yaml.SequenceNode, deep: bool = False) -> PosList:  # type: ignore[override]
        result = PosList(self.construct_object(child, deep=True) for child in node.value)
        result.pos = _mark(self.source_path, node)
        result.item_pos = [_mark(self.source_path, child) for child in node.value]
        return result


def _construct_map(loader: _Loader, node: yaml.MappingNode) -> PosDict:
    return loader.construct_mapping(node)


def _construct_seq(loader: _Loader, node: yaml.SequenceNode) -> PosList:
    return loader.construct_sequence(node)


_Loader.add_constructor("tag:yaml.org,2002:map", _construct_map)
_Loader.add_constructor("tag:yaml.org,2002:seq", _construct_seq)


def load_yaml_text(text: str, path: str = "<string>") -> Any:
    """Parse YAML ``text`` safely; syntax errors become a positioned :class:`VinumError`."""
    loader = _Loader(text)
    loader.source_path = path
    try:
        return loader.get_single_data()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = Position(path, mark.line + 1, mark.column + 1) if mark else Position(path)
        problem = exc.problem or exc.context or "invalid YAML"
        raise VinumError([Diagnostic(where, f"YAML syntax error: {problem}", "check indentation and quoting")]) from None
    except yaml.YAMLError as exc:
        raise VinumError([Diagnostic(Position(path), f"YAML error: {exc}")]) from None
    finally:
        loader.dispose()


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file; a missing or unreadable file is a :class:`VinumError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise VinumError(f"file not found: {p}", where=Position(str(p)), hint="check the path") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise VinumError(f"cannot read {p}: {exc}", where=Position(str(p))) from None
    return load_yaml_text(text, str(p))
