"""Mission events are typed classes: every one survives its JSON form, and nothing matches them by name string."""

from __future__ import annotations

import ast
import json
import types
import typing
from dataclasses import fields
from pathlib import Path
from typing import Any, get_type_hints

import pytest

from vinum_bt.events import Arrived, MissionEvent, UnknownEvent, event_from_dict, mission_events
from vinum_bt.types import Pose2D, RowSide, VineRecord, VineStatus

ROOT = Path(__file__).resolve().parents[1]
SOURCES = [p for d in ("vinum_bt", "behaviours", "benchmarks") for p in (ROOT / d).rglob("*.py")]
TESTS = [p for p in (ROOT / "tests").rglob("*.py") if p.name != "test_mission_events.py"]


def _example(hint: Any) -> Any:
    """A value of type ``hint`` that is not its default."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    origin = typing.get_origin(hint)
    if hint is Any:
        return {"ok": True}
    if origin in (typing.Union, types.UnionType):
        return _example(args[0])
    if origin is tuple:
        return tuple(_example(a) for a in args)
    if origin is list:
        return [_example(args[0])]
    if origin is dict:
        return {"pruned": 2}
    if hint is VineRecord:
        return VineRecord(3, 1.0, 2.0, VineStatus.PRUNED)
    return {bool: True, int: 3, float: 1.25, str: "why", Pose2D: Pose2D(1.0, -2.0, 0.5), RowSide: RowSide.RIGHT}[hint]


def _full(cls: type[MissionEvent]) -> MissionEvent:
    hints = get_type_hints(cls)
    return cls(t=4.5, source="Leaf", **{f.name: _example(hints[f.name]) for f in fields(cls) if f.name not in ("t", "source")})


def _emitted() -> set[str]:
    """The class names every ``emit(...)`` call in the code builds."""
    names = set()
    for path in SOURCES:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "emit" and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Name):
                    continue  # passing an event on (MissionLeaf.emit)
                callee = arg.func if isinstance(arg, ast.Call) else None
                if isinstance(callee, ast.Attribute) and callee.attr == "from_data":
                    callee = callee.value
                assert isinstance(callee, ast.Name), f"{path.relative_to(ROOT)}:{node.lineno}: emit() takes a mission event class instance"
                names.add(callee.id)
    return names


def test_every_emitted_event_is_a_registered_class() -> None:
    registered = {cls.__name__ for cls in mission_events().values()}
    emitted = _emitted()
    assert emitted and emitted <= registered, f"emitted but not mission events: {emitted - registered}"


@pytest.mark.parametrize("cls", sorted(mission_events().values(), key=lambda c: c.name), ids=lambda c: c.name)
def test_every_event_round_trips_through_its_json_form(cls: type[MissionEvent]) -> None:
    event = _full(cls)
    wire = json.loads(json.dumps(event.to_dict()))
    assert wire["kind"] == "mission" and wire["name"] == cls.name and wire["t"] == 4.5 and wire["source"] == "Leaf"
    back = event_from_dict(wire)
    assert type(back) is cls and back.to_dict() == wire
    for f in fields(cls):
        if isinstance(getattr(event, f.name), Pose2D):
            assert getattr(back, f.name) == getattr(event, f.name), "a pose comes back a Pose2D"


def test_an_optional_field_left_unset_is_not_written() -> None:
    assert Arrived(vine_id=2, position_error=0.1).to_dict()["data"] == {"vine_id": 2, "position_error": 0.1}


def test_an_event_name_from_another_version_is_kept_as_read_and_a_wrong_field_is_an_error() -> None:
    old = event_from_dict({"kind": "mission", "t": 1.0, "name": "vine_failed", "source": "Prune", "data": {"vine_id": 4}})
    assert isinstance(old, UnknownEvent) and old.name == "vine_failed" and old.data == {"vine_id": 4}
    assert old.to_dict() == {"kind": "mission", "t": 1.0, "name": "vine_failed", "source": "Prune", "data": {"vine_id": 4}}
    with pytest.raises(ValueError, match="'arrived' has no field 'colour'"):
        event_from_dict({"kind": "mission", "t": 1.0, "name": "arrived", "data": {"vine_id": 1, "colour": "red"}})
    with pytest.raises(ValueError, match="'arrived' field 'goal' is not a pose"):
        event_from_dict({"kind": "mission", "t": 1.0, "name": "arrived", "data": {"vine_id": 1, "goal": {"a": 1}}})
    with pytest.raises(ValueError, match="'pruned'.*vine_id"):
        event_from_dict({"kind": "mission", "t": 1.0, "name": "pruned", "data": {}})


def _names_compared(tree: ast.AST, *, wire: bool = True) -> list[tuple[int, str]]:
    """(line, literal) of every comparison of something's ``name`` with an event name literal (``wire``: a dict's ``"name"`` too)."""
    names = set(mission_events())

    def is_name(node: ast.AST) -> bool:
        if isinstance(node, ast.Attribute):
            return node.attr == "name"
        if not wire:
            return False
        if isinstance(node, ast.Subscript):
            return isinstance(node.slice, ast.Constant) and node.slice.value == "name"
        if isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "get":
            return bool(node.args) and isinstance(node.args[0], ast.Constant) and node.args[0].value == "name"
        return False

    def literals(node: ast.AST) -> list[str]:
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return [node.value]
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            return [v for e in node.elts for v in literals(e)]
        return []

    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(is_name(s) for s in sides):
                found += [(node.lineno, v) for s in sides for v in literals(s) if v in names]
        elif isinstance(node, ast.match_case) and isinstance(node.pattern, ast.MatchValue):
            found += [(node.pattern.lineno, v) for v in literals(node.pattern.value) if v in names]
    return found


def test_no_module_matches_a_mission_event_by_its_name_string() -> None:
    """Code dispatches on the class; tests too, except where they check a log's JSON lines (the wire form)."""
    hits = [f"{p.relative_to(ROOT)}:{line}: {name!r}" for p in SOURCES for line, name in _names_compared(ast.parse(p.read_text(), str(p)))]
    hits += [f"{p.relative_to(ROOT)}:{line}: {name!r}" for p in TESTS for line, name in _names_compared(ast.parse(p.read_text(), str(p)), wire=False)]
    assert not hits, "dispatch on the event class (isinstance/match), not its name: " + ", ".join(hits)


def test_the_name_scan_finds_a_string_comparison() -> None:
    code = 'if event.name == "arrived": pass\nif e["name"] in ("fault", "x"): pass\nmatch event.name:\n    case "pruned": pass\n'
    assert [v for _, v in _names_compared(ast.parse(code))] == ["arrived", "fault", "pruned"]
