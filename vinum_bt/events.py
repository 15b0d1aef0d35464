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
    whenever a leaf reports something: one frozen subclass of :class:`MissionEvent`
    per event (:class:`VineConfirmed`, :class:`RowFitted`, :class:`GoalSent`,
    :class:`Arrived`, :class:`Pruned`, :class:`Skipped`, :class:`Fault` ...), each
    with typed fields, registered under its wire ``name``. Producers build the class;
    consumers dispatch on it (``isinstance``/``match``), never on the name string.

Every event turns into one JSON object with :meth:`to_dict`; the JSONL log
(:mod:`vinum_bt.runner.log`) is these objects, one per line, and
:func:`event_from_dict` reads them back (a mission event as its class; a name this
version does not define as :class:`UnknownEvent`, name and data kept). :func:`jsonable` is the one place a mission
value becomes JSON (enums become their values).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, ClassVar, Protocol, get_type_hints

from vinum_bt.types import Pose2D, RowSide, VineRecord

__all__ = [
    "NodeInfo",
    "NodeStatus",
    "TreeEvent",
    "TickEvent",
    "MissionEvent",
    "UnknownEvent",
    "mission_events",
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


def optional(default: Any = None) -> Any:
    """A mission event field left out of the event's ``data`` while it is ``None``."""
    return field(default=default, metadata={"optional": True})


def wire_key(key: str) -> Any:
    """A required mission event field written under another ``data`` key (``kind`` is the event's own)."""
    return field(metadata={"key": key})


_EVENTS: dict[str, type[MissionEvent]] = {}


@dataclass(frozen=True, kw_only=True)
class MissionEvent:
    """Something that happened in the mission; one subclass per event name (below).

    ``t`` (mission clock seconds) and ``source`` (the emitting leaf's name) are filled
    in by :meth:`vinum_bt.runner.context.MissionContext.emit`; a producer builds the
    subclass with its typed fields only. The wire form is ``{"kind": "mission", "t",
    "name", "source", "data"}``: ``name`` is the class's :attr:`name`, ``data`` its
    other fields (an :func:`optional` field only while it is not ``None``).
    """

    t: float = 0.0
    source: str = ""
    kind: ClassVar[str] = "mission"
    name: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if isinstance(cls.__dict__.get("name"), str):
            if cls.name in _EVENTS:
                raise TypeError(f"mission event {cls.name!r} defined twice ({_EVENTS[cls.name].__name__}, {cls.__name__})")
            _EVENTS[cls.name] = cls

    @property
    def data(self) -> dict[str, Any]:
        """The event's fields as its wire ``data`` keys (values not yet JSON)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name in ("t", "source"):
                continue
            value = getattr(self, f.name)
            if value is None and f.metadata.get("optional"):
                continue
            out[f.metadata.get("key", f.name)] = value
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "t": self.t, "name": self.name, "source": self.source, "data": jsonable(self.data)}

    @classmethod
    def from_data(cls, t: float, source: str, data: dict[str, Any]) -> MissionEvent:
        """Rebuild this event from its wire ``data`` (a ``Pose2D`` field from its ``{x, y, yaw}``)."""
        hints = get_type_hints(cls)
        known = {f.metadata.get("key", f.name): f for f in fields(cls) if f.name not in ("t", "source")}
        extra = sorted(set(data) - set(known))
        if extra:
            raise ValueError(f"mission event {cls.name!r} has no field {', '.join(map(repr, extra))}")
        values: dict[str, Any] = {}
        for key, f in known.items():
            if key not in data:
                continue  # a required one is reported by the constructor
            value = data[key]
            if isinstance(value, dict) and "Pose2D" in str(hints.get(f.name)):
                if not {"x", "y"} <= set(value) <= {"x", "y", "yaw"}:
                    raise ValueError(f"mission event {cls.name!r} field {key!r} is not a pose {{x, y, yaw}}")
                value = Pose2D(**value)
            values[f.name] = value
        try:
            return cls(t=t, source=source, **values)
        except TypeError as exc:
            raise ValueError(f"mission event {cls.name!r}: {exc}") from None


@dataclass(frozen=True, kw_only=True)
class UnknownEvent(MissionEvent):
    """A mission event whose name this vinum_bt does not define (a log from another version): name and data kept as read."""

    event_name: str
    fields_: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:  # type: ignore[override]
        return self.event_name

    @property
    def data(self) -> dict[str, Any]:
        return dict(self.fields_)


Point = tuple[float, float]


# --- perception and the row -------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class VineConfirmed(MissionEvent):
    """A trunk track became a confirmed vine."""

    name: ClassVar[str] = "vine_confirmed"
    vine_id: int
    x: float
    y: float
    hits: int | None = optional()
    spread: float | None = optional()


@dataclass(frozen=True, kw_only=True)
class ClusterNarrowed(MissionEvent):
    """The clustering window narrowed to ``radius`` (m), a fraction of the row's ``spacing`` (m): the prior, or ``estimated`` from the row."""

    name: ClassVar[str] = "cluster_narrowed"
    radius: float
    spacing: float
    estimated: bool


@dataclass(frozen=True, kw_only=True)
class RowFitted(MissionEvent):
    """The row line was fitted (or refitted: ``updated``)."""

    name: ClassVar[str] = "row_fitted"
    method: str | None = optional()
    point: Point | None = optional()
    direction: Point | None = optional()
    heading: float
    side: RowSide | None = optional()
    inliers: list[int] | None = optional()
    residual: float
    sides: int | None = optional()
    updated: bool | None = optional()


@dataclass(frozen=True, kw_only=True)
class RowRejected(MissionEvent):
    """A row fit was rejected: its heading is off the expected one by more than ``tolerance``."""

    name: ClassVar[str] = "row_rejected"
    heading: float
    expected: float
    tolerance: float
    spacing: float
    inliers: list[int]


@dataclass(frozen=True, kw_only=True)
class SearchStep(MissionEvent):
    """The initial search walked ``distance`` metres on to look for the row."""

    name: ClassVar[str] = "search_step"
    distance: float
    goal: Point


# --- walking to a vine ------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class GoalSent(MissionEvent):
    """A navigation goal was sent (``vine_id`` None: not a vine's)."""

    name: ClassVar[str] = "goal_sent"
    vine_id: int | None = None
    goal: Pose2D | None = optional()
    x: float | None = optional()
    y: float | None = optional()


@dataclass(frozen=True, kw_only=True)
class Arrived(MissionEvent):
    """The robot reached a goal; errors from its own pose estimate."""

    name: ClassVar[str] = "arrived"
    vine_id: int | None = None
    goal: Pose2D | None = optional()
    pose: Pose2D | None = optional()
    position_error: float | None = optional()
    heading_error: float | None = optional()
    duration: float | None = optional()
    error_m: float | None = optional()


@dataclass(frozen=True, kw_only=True)
class Backstep(MissionEvent):
    """A goal ``distance`` metres back up the row, to try a vine again."""

    name: ClassVar[str] = "backstep"
    vine_id: int
    distance: float
    goal: Point


@dataclass(frozen=True, kw_only=True)
class GapRelook(MissionEvent):
    """A second look, with relaxed thresholds, at a gap where the row's spacing expects a vine at ``expected``, from ``goal``."""

    name: ClassVar[str] = "gap_relook"
    expected: Point
    goal: Pose2D
    row_end: bool | None = optional()  # the end look: one spacing past the last vine handled (NextGap's row_end)


@dataclass(frozen=True, kw_only=True)
class Realigned(MissionEvent):
    """The row's tracks moved onto the trunks seen now, through ``vines`` confirmed vines; the largest move ``moved_m``."""

    name: ClassVar[str] = "realigned"
    vines: int
    moved_m: float


@dataclass(frozen=True, kw_only=True)
class Sighted(MissionEvent):
    """The camera looked for the target trunk (``seen``) before the approach."""

    name: ClassVar[str] = "sighted"
    vine_id: int
    seen: bool
    objects: int | None = optional()
    target: Point | None = optional()
    landmarks: int | None = optional()
    track_offset_m: float | None = optional()
    staged: bool | None = optional()
    relaxed: bool | None = optional()  # its frames showed no object at all: looked at again with relaxed thresholds
    look_turn_rad: float | None = optional()  # no landmark will be in view after the walk: it ends turned this far to see the target


@dataclass(frozen=True, kw_only=True)
class Staged(MissionEvent):
    """The robot walks first to a staging pose ``standoff_m`` short of the goal that still sees the target (or turns ``turn_rad`` on the spot to see it)."""

    name: ClassVar[str] = "staged"
    vine_id: int
    goal: Pose2D
    standoff_m: float
    turn_rad: float | None = optional()


@dataclass(frozen=True, kw_only=True)
class Looked(MissionEvent):
    """No landmark in view after the walk: the robot turned ``turn_rad`` to see the target itself, on the spot or at the end of its walk (``on_walk``).

    ``seen``: it did, ``shift_m`` from where it was sighted, putting the arm base
    ``residual_m`` from its ideal point; ``used`` false: past the look's gate, not used.
    """

    name: ClassVar[str] = "looked"
    vine_id: int
    turn_rad: float
    seen: bool
    shift_m: float | None = optional()
    residual_m: float | None = optional()
    used: bool | None = optional()
    on_walk: bool | None = optional()


@dataclass(frozen=True, kw_only=True)
class Corrected(MissionEvent):
    """A corrective step toward the re-sighted trunk."""

    name: ClassVar[str] = "corrected"
    vine_id: int
    residual_m: float
    step: int
    goal: Pose2D
    landmarks: int


@dataclass(frozen=True, kw_only=True)
class Residual(MissionEvent):
    """The arrival residual after correction (``measured`` False: ``reason`` says why not)."""

    name: ClassVar[str] = "residual"
    vine_id: int
    residual_m: float
    initial_m: float
    tries: int
    measured: bool
    reason: str | None = optional()
    landmarks: int | None = optional()
    landmark_rms_m: float | None = optional()
    drift_m: float | None = optional()
    stride_scale: float | None = optional()  # the odometry's stride scale learned, with this walk (vinum_bt/geometry/stride.py)
    looked: bool | None = optional()  # measured on a look at the target itself (no landmark after the walk)
    from_tracks: bool | None = optional()  # not sighted before the walk: measured against the map's tracks (CheckArrival track_landmarks)
    relaxed: bool | None = optional()  # the last measurement's frames showed no object at all: looked at again with relaxed thresholds


# --- at a vine --------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Reached(MissionEvent):
    """The mission says it stands at vine ``vine_id`` (the simulator scores the true pose now)."""

    name: ClassVar[str] = "reached"
    vine_id: int
    x: float
    y: float


@dataclass(frozen=True, kw_only=True)
class Skipped(MissionEvent):
    """A vine was given up (``status``: the ledger's status, ``reason`` why)."""

    name: ClassVar[str] = "skipped"
    vine_id: int
    x: float | None = optional()
    y: float | None = optional()
    status: str | None = optional()
    reason: str


@dataclass(frozen=True, kw_only=True)
class Resumed(MissionEvent):
    """A vine was settled in an earlier run (the ledger's record ``ledger_id``); not done again."""

    name: ClassVar[str] = "resumed"
    vine_id: int
    ledger_id: int
    status: str
    reason: str


@dataclass(frozen=True, kw_only=True)
class PruneStarted(MissionEvent):
    """Pruning began (``dwell``: standing still for the prune time instead of running the arm)."""

    name: ClassVar[str] = "prune_started"
    vine_id: int
    dwell: float


@dataclass(frozen=True, kw_only=True)
class Pruned(MissionEvent):
    """A vine was pruned in ``duration`` seconds (``result``: the arm's, when it ran)."""

    name: ClassVar[str] = "pruned"
    vine_id: int
    duration: float | None = optional()
    dwell: bool | None = optional()
    result: Any = optional()


@dataclass(frozen=True, kw_only=True)
class Scored(MissionEvent):
    """The simulator scored an arrival against the ground truth (:class:`vinum_bt.robot.sim.scoring.Arrival`)."""

    name: ClassVar[str] = "scored"
    stamp: float
    requested_id: int
    vine_id: int
    target_kind: str = wire_key("kind")
    error_m: float
    heading_error_rad: float
    true_pose: Pose2D
    believed_pose: Pose2D
    arm_base: Point
    desired: Point
    vine_number: int | None
    false_vine: bool


# --- the operator -----------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class ConfirmRequested(MissionEvent):
    """The mission asks the operator to confirm vine ``vine_id`` (``on_timeout`` after ``timeout`` s)."""

    name: ClassVar[str] = "confirm_requested"
    vine_id: int
    x: float
    y: float
    timeout: float
    on_timeout: str


@dataclass(frozen=True, kw_only=True)
class OperatorDecision(MissionEvent):
    """The answer to a confirmation (``who``: operator or timeout)."""

    name: ClassVar[str] = "operator_decision"
    vine_id: int
    who: str
    decision: str
    reason: str


@dataclass(frozen=True, kw_only=True)
class OperatorCommand(MissionEvent):
    """An operator command (pause, resume, stop, skip ...); ``source`` is who gave it."""

    name: ClassVar[str] = "operator"
    decision: str
    vine_id: int | None = None
    reason: str = ""


# --- faults and the end -----------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Fault(MissionEvent):
    """Something failed at ``stage`` (navigate, prune, clock, camera, initial_search ...)."""

    name: ClassVar[str] = "fault"
    stage: str
    vine_id: int | None = optional()
    reason: str
    attempt: int | None = optional()


@dataclass(frozen=True, kw_only=True)
class SuspectedMissing(MissionEvent):
    """No vine where the row's spacing expects one: recorded as missing under a negative id."""

    name: ClassVar[str] = "suspected_missing"
    vine_id: int
    x: float
    y: float
    reason: str


@dataclass(frozen=True, kw_only=True)
class RowCompleted(MissionEvent):
    """The row's outcome: counts per status, what was never visited, and whether the row is done.

    ``crowded``: pairs of vines handled nearer each other along the row than
    RowComplete's ``crowded_fraction`` of its spacing (one of each pair is no vine).
    """

    name: ClassVar[str] = "row_complete"
    counts: dict[str, int]
    vines: int
    unvisited: list[int]
    unvisited_on_row: list[int]
    unvisited_beside: list[int]
    missing: list[list[float]]
    complete: bool
    headline: str
    records: list[VineRecord]
    crowded: list[list[int]] | None = optional()


@dataclass(frozen=True, kw_only=True)
class RunEnded(MissionEvent):
    """The last event of a run: the root's status, why it stopped, what was left undone."""

    name: ClassVar[str] = "run_ended"
    status: str
    reason: str
    ticks: int
    terminated: list[str]
    incomplete: list[str]
    error: str | None = optional()


def mission_events() -> dict[str, type[MissionEvent]]:
    """Every mission event class by its wire name."""
    return dict(_EVENTS)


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
        name, data, t, source = obj["name"], dict(obj.get("data") or {}), obj["t"], obj.get("source", "")
        cls = _EVENTS.get(name)
        if cls is None:
            return UnknownEvent(t=t, source=source, event_name=str(name), fields_=data)
        return cls.from_data(t, source, data)
    raise ValueError(f"unknown event kind {kind!r}")


class EventSource(Protocol):
    """What an adapter may do with the run's event stream (:class:`vinum_bt.runner.events.EventStream`): listen, and report."""

    def subscribe(self, subscriber: Callable[[Event], None], *, record: bool = False) -> Callable[[], None]: ...

    def publish(self, event: Event) -> None: ...
