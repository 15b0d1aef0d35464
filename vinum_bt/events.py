"""The events of a run: what the event stream carries, and their one JSON form.

Everything that watches a run reads the run's event stream
(:class:`vinum_bt.runner.events.EventStream`) and nothing else: the terminal view,
the web dashboard, the JSONL recorder, the MCAP recorder, the per-vine ledger, the
report. This module, below the leaves, the runner and the adapters, defines what
flows on it. Three kinds of event exist:

``tree``
    once, before the first tick: the static structure of the tree, one
    :class:`NodeInfo` per node (id, parent, path, type, ports and their keys).
``tick``
    after every tick: a :class:`TickEvent` with each node's status and feedback,
    plus the mission values a viewer shows (``mission``: robot pose, vines, row...).
``mission``
    whenever a leaf reports something: :class:`MissionEvent` (``vine_confirmed``,
    ``row_fitted``, ``goal_sent``, ``arrived``, ``pruned``, ``skipped``, ``fault``,
    ``score`` ...), with a free-form JSON-able ``data`` dict.

Every event turns into one JSON object with :meth:`to_dict`; the JSONL log
(:mod:`vinum_bt.runner.log`) is these objects, one per line, and
:func:`event_from_dict` reads them back. :func:`jsonable` is the one place a mission
value becomes JSON (enums become their values).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Protocol

__all__ = [
    "NodeInfo",
    "NodeStatus",
    "TreeEvent",
    "TickEvent",
    "MissionEvent",
    "Event",
    "EventSource",
    "jsonable",
    "event_from_dict",
]


def jsonable(value: Any) -> Any:
    """Turn mission values (dataclasses, enums, numpy scalars/arrays, tuples) into JSON data.

    The one place values become JSON: an enum becomes its value (a ``str`` enum too:
    ``VineStatus.PRUNED`` -> ``"pruned"``, never the enum object itself), a
    non-finite float ``None``.
    """
    if isinstance(value, enum.Enum):
        return jsonable(value.value)
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in fields(value)}  # no deep copy, unlike asdict
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy
        return jsonable(value.tolist())
    return repr(value)


@dataclass(frozen=True)
class NodeInfo:
    """Static facts about one node, sent once in the ``tree`` event."""

    id: str
    parent: str | None
    name: str
    path: str
    type: str
    ports: dict[str, str] = field(default_factory=dict)  # port name -> blackboard key or literal
    children: tuple[str, ...] = ()


@dataclass(frozen=True)
class NodeStatus:
    """One node's state after a tick."""

    id: str
    status: str  # INVALID | RUNNING | SUCCESS | FAILURE
    feedback: str = ""


@dataclass(frozen=True)
class TreeEvent:
    """The tree's structure; first event of every run."""

    tree_name: str
    source: str
    nodes: tuple[NodeInfo, ...]
    meta: dict[str, Any] = field(default_factory=dict)
    kind: str = "tree"

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "tree_name": self.tree_name,
            "source": self.source,
            "meta": jsonable(self.meta),
            "nodes": [jsonable(n) for n in self.nodes],
        }


@dataclass(frozen=True)
class TickEvent:
    """Every node's status after tick ``seq`` at time ``t`` (clock seconds)."""

    seq: int
    t: float
    status: str
    nodes: tuple[NodeStatus, ...]
    mission: dict[str, Any] = field(default_factory=dict)
    kind: str = "tick"

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "seq": self.seq,
            "t": self.t,
            "status": self.status,
            "nodes": [[n.id, n.status, n.feedback] for n in self.nodes],
            "mission": jsonable(self.mission),
        }


@dataclass(frozen=True)
class MissionEvent:
    """Something that happened in the mission (a vine confirmed, a goal sent, ...)."""

    t: float
    name: str
    data: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    kind: str = "mission"

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "t": self.t, "name": self.name, "source": self.source, "data": jsonable(self.data)}


Event = TreeEvent | TickEvent | MissionEvent


def event_from_dict(obj: dict[str, Any]) -> Event:
    """Rebuild an event from its :meth:`to_dict` form (used by log replay)."""
    kind = obj.get("kind")
    if kind == "tree":
        nodes = tuple(
            NodeInfo(
                id=n["id"],
                parent=n.get("parent"),
                name=n["name"],
                path=n["path"],
                type=n["type"],
                ports=dict(n.get("ports") or {}),
                children=tuple(n.get("children") or ()),
            )
            for n in obj["nodes"]
        )
        return TreeEvent(obj["tree_name"], obj.get("source", ""), nodes, dict(obj.get("meta") or {}))
    if kind == "tick":
        statuses = tuple(NodeStatus(i, s, f) for i, s, f in obj["nodes"])
        return TickEvent(obj["seq"], obj["t"], obj["status"], statuses, dict(obj.get("mission") or {}))
    if kind == "mission":
        return MissionEvent(obj["t"], obj["name"], dict(obj.get("data") or {}), obj.get("source", ""))
    raise ValueError(f"unknown event kind {kind!r}")


class EventSource(Protocol):
    """What an adapter may do with the run's event stream (:class:`vinum_bt.runner.events.EventStream`): listen."""

    def subscribe(self, subscriber: Callable[[Event], None], *, record: bool = False) -> Callable[[], None]: ...
