"""The built-in node types of the tree language: composites and py_trees decorators.

The decorator table is derived from py_trees itself (the same set of classes the
XML parser accepts, ``py_trees.parsers.behaviour_tree_xml.DECORATOR_NODES``), with
each constructor parameter's type and default read from its signature, so every
py_trees decorator is available under its snake_case name (``retry``,
``running_is_failure``, ``oneshot`` ...) with exactly its own parameters. Two BT.CPP
v4 nodes py_trees lacks are added (:mod:`~vinum_bt.tree.btcpp_nodes`):
``sequence_with_memory`` and ``delay``; py_trees' XML dialect has no form for them.
``retry`` keeps py_trees' class's parameters and XML tag but ticks as BT.CPP v4's
does (a child that ran and failed is tried again within the tick).

This module also holds the one conversion of literals used everywhere: a YAML or XML
literal is turned into the string form py_trees' ``convert_str_to_type`` accepts
(:func:`literal_text`) and converted to the declared type (:func:`convert_literal`),
which is what the XML parser and ``PortsMixin.setup_ports`` do with it later.
"""

from __future__ import annotations

import enum
import inspect
import re
from dataclasses import dataclass
from typing import Any

import py_trees
from py_trees.parsers.behaviour_tree_xml import DECORATOR_NODES
from py_trees.ports_utils import collect_type_hints, convert_str_to_type

from vinum_bt.tree.btcpp_nodes import Delay, Retry, SequenceWithMemory
from vinum_bt.validate import MAX_SECONDS, Range, check_number

__all__ = [
    "CompositeKind",
    "DecoratorKind",
    "ParamInfo",
    "COMPOSITES",
    "DECORATORS",
    "DECORATORS_BY_TAG",
    "NOT_IN_PY_TREES_XML",
    "CONDITION_OPS",
    "literal_text",
    "default_text",
    "convert_literal",
    "PARAM_RANGES",
    "range_problem",
    "type_name",
    "choices_of",
]


@dataclass(frozen=True)
class ParamInfo:
    """One parameter of a built-in node: its type, and its default (``required`` if none)."""

    type: Any
    default: Any = None
    required: bool = True
    description: str = ""


@dataclass(frozen=True)
class CompositeKind:
    """A composite node type: its py_trees class, XML tag and fields."""

    name: str
    cls: type
    xml_tag: str
    params: dict[str, ParamInfo]


@dataclass(frozen=True)
class DecoratorKind:
    """A decorator node type: its py_trees class (the XML tag is the class name) and parameters."""

    name: str
    cls: type
    params: dict[str, ParamInfo]

    @property
    def xml_tag(self) -> str:
        """The BT.CPP/py_trees XML tag: the class name."""
        return self.cls.__name__


_MEMORY = ParamInfo(bool, True, False, "remember the running child between ticks")
COMPOSITES: dict[str, CompositeKind] = {
    "sequence": CompositeKind("sequence", py_trees.composites.Sequence, "Sequence", {"memory": _MEMORY}),
    "selector": CompositeKind("selector", py_trees.composites.Selector, "Selector", {"memory": _MEMORY}),
    "fallback": CompositeKind("fallback", py_trees.composites.Selector, "Fallback", {"memory": _MEMORY}),
    "sequence_with_memory": CompositeKind("sequence_with_memory", SequenceWithMemory, "SequenceWithMemory", {}),
    "parallel": CompositeKind(
        "parallel",
        py_trees.composites.Parallel,
        "Parallel",
        {
            "policy": ParamInfo(str, "success_on_one", False, "success_on_all or success_on_one"),
            "synchronise": ParamInfo(bool, True, False, "stop ticking children that already succeeded"),
        },
    ),
}
PARALLEL_POLICIES = ("success_on_all", "success_on_one")

# eternal_guard's condition is a blackboard comparison (never code).
CONDITION_OPS = ("==", "!=", "<", "<=", ">", ">=", "exists")

_SNAKE_OVERRIDES = {"OneShot": "oneshot"}


def _snake(name: str) -> str:
    return _SNAKE_OVERRIDES.get(name) or re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def _decorator_params(cls: type) -> dict[str, ParamInfo]:
    if cls is py_trees.decorators.EternalGuard:
        return {"condition": ParamInfo(dict, None, True, "{key, op, value}: a blackboard comparison")}
    hints = collect_type_hints(cls)
    params: dict[str, ParamInfo] = {}
    for pname, param in inspect.signature(cls).parameters.items():
        if pname in ("self", "name", "child") or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
            continue
        has_default = param.default is not inspect.Parameter.empty
        params[pname] = ParamInfo(hints.get(pname, str), param.default if has_default else None, not has_default)
    return params


DECORATORS: dict[str, DecoratorKind] = {
    _snake(cls.__name__): DecoratorKind(_snake(cls.__name__), cls, _decorator_params(cls)) for cls in sorted(DECORATOR_NODES.values(), key=lambda c: c.__name__)
}
# retry: py_trees' class and parameters, ticked as BT.CPP v4 ticks RetryUntilSuccessful (btcpp_nodes)
DECORATORS["retry"] = DecoratorKind("retry", Retry, _decorator_params(Retry))
# py_trees' XML dialect: its tags (lower case) -> decorator kinds; the BT.CPP-only ones are added below.
DECORATORS_BY_TAG: dict[str, DecoratorKind] = {kind.xml_tag.lower(): kind for kind in DECORATORS.values()}
DECORATORS["delay"] = DecoratorKind("delay", Delay, _decorator_params(Delay))
# The node types py_trees' XML dialect cannot write (BT.CPP's own nodes).
NOT_IN_PY_TREES_XML = frozenset({"sequence_with_memory", "delay"})


class LiteralError(ValueError):
    """A value that cannot be written as a py_trees literal (null, a mapping, a comma in a list item)."""


def literal_text(value: Any) -> str:
    """The string py_trees' parser would hold for ``value`` (what an XML attribute would say)."""
    if value is None:
        raise LiteralError("a value cannot be null (py_trees ports never hold None)")
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return str(value)
    if isinstance(value, list):
        items = [literal_text(v) for v in value]
        if any("," in item or ";" in item for item in items):
            raise LiteralError("list items cannot contain ',' or ';' (py_trees splits lists on them)")
        return ",".join(items)
    raise LiteralError(f"a {type(value).__name__} cannot be a literal; wire it with a {{key}}")


def default_text(value: Any) -> str:
    """A port default as people read it: its literal text, or its repr when it has none."""
    try:
        return literal_text(value)
    except LiteralError:
        return repr(value)


def convert_literal(text: str, target: Any) -> tuple[bool, Any]:
    """Convert ``text`` to ``target`` exactly as py_trees does; ``(False, text)`` when it cannot.

    Numbers must be finite and of at most :data:`~vinum_bt.validate.MAX_DIGITS` digits
    (the rule of :func:`vinum_bt.validate.check_number`): no ``nan``, ``inf`` or 5000 digits.
    """
    if target is Any or target is object:
        return True, text
    if len(text) > 10_000:
        return False, text
    try:
        ok, value = convert_str_to_type(text, target)
    except (ValueError, TypeError, ImportError, AttributeError):
        return False, text
    items = value if isinstance(value, (list, tuple)) else [value]
    if ok and any(isinstance(v, (int, float)) and not isinstance(v, bool) and check_number(v) for v in items):
        return False, text
    return ok, value


PARAM_RANGES: dict[tuple[str, str], Range] = {
    ("retry", "num_failures"): Range(1, 1000, integer=True),
    ("repeat", "num_success"): Range(-1, 1_000_000, integer=True),
    ("timeout", "duration"): Range(0.0, MAX_SECONDS, positive=True),
    ("delay", "duration"): Range(0.0, MAX_SECONDS),
}
"""The range of each numeric decorator parameter (``-1`` repeats for ever)."""


def range_problem(limits: dict[Any, Range], key: Any, value: Any) -> str:
    """Why ``value`` is outside ``limits[key]`` ('' when it is inside, or there is no limit)."""
    limit = limits.get(key)
    if limit is None or isinstance(value, (str, bool)) or not isinstance(value, (int, float)):
        return ""
    return limit.problem(value)


def choices_of(tp: Any) -> list[str]:
    """The values a port of enum type ``tp`` accepts (``[]`` for any other type)."""
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return [str(member.value) for member in tp]
    return []


def type_name(tp: Any) -> str:
    """A short readable name for a port or parameter type: ``float``, ``list[float]``, ``Approach``."""
    if isinstance(tp, type) and not getattr(tp, "__args__", None):
        return tp.__name__
    return re.sub(r"\b(?:[a-z_][a-z0-9_]*\.)+([A-Za-z_])", r"\1", str(tp).replace("typing.", ""))
