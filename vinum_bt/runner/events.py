"""The event stream: one ordered stream of events per run, and its subscribers.

Everything that watches a run reads this stream and nothing else (DESIGN.md, "The
event stream"): the terminal view, the web dashboard, the JSONL recorder, the MCAP
recorder, the per-vine ledger, the report. Three kinds of event exist:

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
(:mod:`vinum_bt.runner.log`) is these objects, one per line. Subscribers are called
synchronously on the tick thread, so they must be quick: slow consumers (a browser)
put events on their own bounded queue and drop when it is full.
"""

from __future__ import annotations

import enum
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any

from vinum_bt.errors import RecordError

__all__ = [
    "NodeInfo",
    "NodeStatus",
    "TreeEvent",
    "TickEvent",
    "MissionEvent",
    "Event",
    "EventStream",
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


Subscriber = Callable[[Event], None]


def _name_of(subscriber: Subscriber) -> str:
    return getattr(subscriber, "__qualname__", None) or type(subscriber).__name__


class EventStream:
    """A synchronous publish/subscribe hub for one run's events.

    ``publish`` calls every subscriber in subscription order. Two kinds exist:

    * **viewers** (the default): best-effort. A viewer that raises is dropped with a
      warning on stderr (kept on ``errors``), so a broken viewer can never stop the
      mission;
    * **must-deliver records** (``subscribe(..., record=True)``: the ledger, the trial
      log, the MCAP recorder). One that raises is dropped too, its
      :class:`~vinum_bt.errors.RecordError` is kept on ``failure`` (the first one), and
      every ``on_failure`` callback runs at once: the runner holds the robot and stops
      the mission (``vinum run`` exits 3).
    """

    def __init__(self) -> None:
        self._subscribers: list[tuple[Subscriber, bool]] = []
        self.errors: list[str] = []
        self.failure: RecordError | None = None
        self._on_failure: list[Callable[[RecordError], None]] = []

    def subscribe(self, subscriber: Subscriber, *, record: bool = False) -> Callable[[], None]:
        """Add ``subscriber`` (a must-deliver one when ``record``); returns a function that removes it again."""
        entry = (subscriber, record)
        self._subscribers.append(entry)

        def unsubscribe() -> None:
            if entry in self._subscribers:
                self._subscribers.remove(entry)

        return unsubscribe

    def on_failure(self, callback: Callable[[RecordError], None]) -> None:
        """Call ``callback`` with the error when a must-deliver record fails (or :meth:`fail` is called)."""
        self._on_failure.append(callback)

    def fail(self, error: RecordError) -> None:
        """Report a failed must-deliver record (from a subscriber, or a leaf writing the ledger)."""
        if self.failure is None:
            self.failure = error
        for callback in list(self._on_failure):
            callback(error)

    def publish(self, event: Event) -> None:
        """Hand ``event`` to every subscriber."""
        for entry in list(self._subscribers):
            subscriber, record = entry
            try:
                subscriber(event)
            except Exception as exc:  # a viewer bug must not stop the robot; a lost record must
                if entry in self._subscribers:
                    self._subscribers.remove(entry)
                if record:
                    error = exc if isinstance(exc, RecordError) else RecordError(f"the record of {_name_of(subscriber)}", "?", exc)
                    self.errors.append(str(error))
                    self.fail(error)
                else:
                    message = f"{_name_of(subscriber)}: {exc!r}"
                    self.errors.append(message)
                    print(f"vinum: warning: viewer {message}; it is dropped, the mission goes on", file=sys.stderr)
