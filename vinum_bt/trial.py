"""The trial-state fold: what a viewer or the report shows at one tick, folded from the event stream.

It sits below the viewers (:mod:`vinum_bt.viz`) and the report (:mod:`vinum_bt.mission.report`),
which both use it. Every viewer (the terminal view, the web dashboard, the report) reads the same stream
of events and needs the same derived facts: each node's status, the robot's path, the
vines with their status, the counters (confirmed / visited / total), how far along the
row the robot is, which leaf is running, the last mission events. :class:`TrialState`
computes them once, in one place, from the events' JSON form
(:meth:`~vinum_bt.events.TickEvent.to_dict` and friends), so a live run and the
replay of its log give the very same *frames*:

``{"type": "tree", ...}``
    the tree's structure (the ``tree`` event's dict);
``{"type": "tick", "seq", "t", "status", "nodes", "mission", "vines", "summary",
"new_events", "recent_events", "blackboard"}``
    everything a viewer draws for one tick; self-contained, so a viewer that drops
    frames (a slow browser) still draws a correct picture from the next one;
``{"type": "ended", "t", "status", "reason", "event"}``
    the run is over (the runner's ``run_ended`` event, which no tick follows).

Mission values are optional and may be partial (``pose``, ``tracks``, ``row``,
``goal``, ``current_vine``, ``detections``, ``vines``); whatever is missing is simply
not drawn. A tick's ``blackboard`` value holds only the port values that changed
(:mod:`vinum_bt.runner.blackboard`); the tree frame lists every port's key once
(``blackboard_keys``) and a tick frame's ``blackboard`` holds, in that order, each
key's value so far (its text, or None before any). Vines are merged from three sources, later ones winning: confirmed
``tracks``, mission events that name a vine (``vine_confirmed``, ``arrived``,
``pruned``, ``skipped``, ``failed``, ``scored``), and the ledger's ``vines`` value.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from typing import Any

from vinum_bt.events import (
    Arrived,
    Backstep,
    ConfirmRequested,
    Corrected,
    Event,
    Fault,
    GoalSent,
    Looked,
    MissionEvent,
    OperatorCommand,
    OperatorDecision,
    Pruned,
    PruneStarted,
    Reached,
    Residual,
    Resumed,
    RowCompleted,
    RowFitted,
    RunEnded,
    Scored,
    SearchStep,
    Sighted,
    Skipped,
    Staged,
    SuspectedMissing,
    UnknownEvent,
    VineConfirmed,
    event_from_dict,
    jsonable,
)

__all__ = [
    "VISITED",
    "TrialState",
    "vine_id_of",
    "arrival_error_of",
    "describe_event",
    "typed_event",
    "goal_pose",
    "running_leaves",
    "short_name",
]

# A vine counts as visited once it reached one of these statuses (VineStatus values).
VISITED = frozenset({"reached", "pruned", "skipped", "failed"})

# The vine status a mission event implies.
_EVENT_STATUS: dict[type[MissionEvent], str] = {
    VineConfirmed: "pending",
    Arrived: "reached",
    Reached: "reached",
    SuspectedMissing: "suspected_missing",
    Pruned: "pruned",
    Skipped: "skipped",
}
# A status never goes back to an earlier one of these (a late re-confirmation of a
# pruned vine must not make it pending again).
_RANK = {"pending": 0, "suspected_missing": 1, "reached": 1, "pruned": 2, "skipped": 2, "failed": 2}


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value) if math.isfinite(value) else None


def vine_id_of(data: dict[str, Any]) -> int | None:
    """The vine an event's data names, or None.

    ``requested_id`` (the mission's id of the vine the simulator scored) comes first,
    then ``vine_id``, ``vine`` and ``id``; a value may itself be a vine (``{"id": ...}``).
    """
    for key in ("requested_id", "vine_id", "vine", "id"):
        value = data.get(key)
        if isinstance(value, dict):
            value = value.get("id", value.get("vine_id"))
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    return None


def arrival_error_of(data: dict[str, Any]) -> float | None:
    """The arrival error (metres) an event's data or a vine record carries, or None."""
    for key in ("arrival_error_m", "error_m", "error"):
        value = _number(data.get(key))
        if value is not None:
            return value
    return None


def goal_pose(goal: Any) -> dict[str, float] | None:
    """The ``{x, y, yaw}`` of a shown goal: a Pose2D, or an Approach (its ``goal``)."""
    if isinstance(goal, dict) and isinstance(goal.get("goal"), dict):
        goal = goal["goal"]
    if isinstance(goal, dict) and _number(goal.get("x")) is not None and _number(goal.get("y")) is not None:
        return {"x": float(goal["x"]), "y": float(goal["y"]), "yaw": _number(goal.get("yaw")) or 0.0}
    return None


def _format_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.2f}"
    if isinstance(value, (list, dict)):
        return f"[{len(value)}]"
    return str(value)


def _cm(value: Any) -> str:
    number = _number(value)
    return f"{number * 100:.1f} cm" if number is not None else "?"


def _at(data: dict[str, Any]) -> str:
    x, y = _number(data.get("x")), _number(data.get("y"))
    return f" at ({x:.2f}, {y:.2f})" if x is not None and y is not None else ""


def _goal(data: dict[str, Any]) -> str:
    goal = data.get("goal")
    if isinstance(goal, list) and len(goal) >= 2:
        goal = {"x": goal[0], "y": goal[1]}
    pose = goal_pose(goal)
    return f" to ({pose['x']:.2f}, {pose['y']:.2f})" if pose else ""


def _why(data: dict[str, Any]) -> str:
    return f": {data['reason']}" if data.get("reason") else ""


def _vine(data: dict[str, Any]) -> str:
    vine = vine_id_of(data)
    return f"vine {vine}" if vine is not None else "the row"


# One sentence per mission event class (from its JSON data, tolerant of a log's
# missing keys); others get the generic "name key=value ..." line.
_SENTENCES: dict[type[MissionEvent], Callable[[dict[str, Any]], str]] = {
    VineConfirmed: lambda d: f"Vine {vine_id_of(d)} confirmed{_at(d)} ({d.get('hits', '?')} sightings)",
    GoalSent: lambda d: f"Goal sent{_goal(d)} for {_vine(d)}",
    Staged: lambda d: f"Staged before vine {vine_id_of(d)}, {_cm(d.get('standoff_m'))} back",
    Sighted: lambda d: f"Vine {vine_id_of(d)} " + ("in sight again" if d.get("seen") else "not in sight from here"),
    Looked: lambda d: (
        f"Looked at vine {vine_id_of(d)} itself{' at the end of the walk' if d.get('on_walk') else ''}: "
        + (f"{_cm(d.get('shift_m'))} from where it was sighted" + ("" if d.get("used", True) else ", not used (past the gate)") if d.get("seen") else "not seen")
    ),
    Corrected: lambda d: f"Corrected the approach to vine {vine_id_of(d)}: {_cm(d.get('residual_m'))} off, step {d.get('step', '?')}",
    Residual: lambda d: f"Vine {vine_id_of(d)}: {_cm(d.get('residual_m'))} from the goal after {d.get('tries', 0)} correction(s)",
    RowFitted: lambda d: (
        ("Row line updated" if d.get("updated") else "Row line fitted")
        + f" ({d.get('method', '?')}): {len(d.get('inliers') or [])} vines, heading {math.degrees(float(d['heading'])):.1f}°, residual {_cm(d.get('residual'))}"
    ),
    Arrived: lambda d: (
        "Arrived" + (f" at vine {vine_id_of(d)}" if vine_id_of(d) is not None else "") + (f", {_cm(arrival_error_of(d))} off" if arrival_error_of(d) is not None else "")
    ),
    ConfirmRequested: lambda d: (
        f"Asked the operator to confirm pruning vine {vine_id_of(d)}" + (f" ({float(d['timeout']):g} s, then {d.get('on_timeout', 'skip')})" if _number(d.get("timeout")) else "")
    ),
    OperatorDecision: lambda d: f"Vine {vine_id_of(d)}: {d.get('decision', '?')} by {d.get('who', 'the operator')}{_why(d)}",
    OperatorCommand: lambda d: f"Operator: {str(d.get('decision', '?')).replace('_', ' ')}",
    PruneStarted: lambda d: f"Pruning vine {vine_id_of(d)}",
    Pruned: lambda d: f"Vine {vine_id_of(d)} pruned" + (f" in {float(d['duration']):.1f} s" if _number(d.get("duration")) is not None else ""),
    Skipped: lambda d: f"Vine {vine_id_of(d)} skipped{_why(d)}",
    Scored: lambda d: f"Simulator: arm base {_cm(d.get('error_m'))} from where it should be at vine {vine_id_of(d)}",
    Fault: lambda d: f"Fault in {str(d.get('stage', '?')).replace('_', ' ')}" + (f" (vine {vine_id_of(d)})" if vine_id_of(d) is not None else "") + _why(d),
    SearchStep: lambda d: f"Searching: a step{_goal(d)}",
    Backstep: lambda d: f"Stepping back from vine {vine_id_of(d)} to look again",
    Resumed: lambda d: f"Vine {vine_id_of(d)} already {d.get('status', 'done')} in the ledger: not visited again",
    RowCompleted: lambda d: f"Row complete: {d.get('vines', '?')} vines",
    RunEnded: lambda d: f"Run ended: {d.get('status', '?')} ({d.get('reason', '?')}) after {d.get('ticks', '?')} ticks",
}


def typed_event(obj: dict[str, Any]) -> MissionEvent:
    """The mission event class of a ``mission`` event dict; one whose data does not fit its class (another program's log) is an :class:`UnknownEvent`."""
    try:
        event = event_from_dict({**obj, "kind": "mission", "t": obj.get("t", 0.0)})
    except (KeyError, TypeError, ValueError):
        event = None
    if isinstance(event, MissionEvent):
        return event
    return UnknownEvent(t=obj.get("t", 0.0), source=str(obj.get("source", "")), event_name=str(obj.get("name", "")), fields_=dict(obj.get("data") or {}))


def describe_event(event: MissionEvent) -> str:
    """One readable sentence for a mission event."""
    data = jsonable(event.data)
    sentence = _SENTENCES.get(type(event))
    if sentence is not None:
        try:
            return sentence(data)
        except (TypeError, ValueError, KeyError):
            pass  # unexpected data: the generic line below still says it all
    parts = [f"{k}={_format_value(v)}" for k, v in data.items() if not isinstance(v, (list, dict)) and v is not None]
    text = event.name or "?"
    return f"{text} {' '.join(parts)}" if parts else text


def short_name(name: str) -> str:
    """A node's name without its subtree namespace (``Row.EveryVine.Vine`` -> ``Vine``)."""
    return name.rsplit(".", 1)[-1] or name


def running_leaves(nodes: dict[str, dict[str, Any]], statuses: dict[str, str]) -> list[str]:
    """Ids of the RUNNING nodes none of whose children is RUNNING (the running path's tips)."""
    tips = []
    for node_id, info in nodes.items():
        if statuses.get(node_id) != "RUNNING":
            continue
        if not any(statuses.get(child) == "RUNNING" for child in info.get("children") or ()):
            tips.append(node_id)
    return tips


class TrialState:
    """Fold a run's events (their dict form) into viewer frames; see the module docstring.

    ``apply(obj)`` takes one event dict and returns the frame it produced (a tree or a
    tick frame) or None (a mission event, folded into the next tick's frame). The
    attributes hold the state after the last event: ``nodes`` (id -> node info dict, in
    tree order), ``statuses``/``feedback`` (id -> value), ``seq``, ``t``, ``status``,
    ``mission``, ``events`` (every mission event so far), ``path`` (robot ``[x, y]``
    per tick), ``stage_time`` (seconds spent with each running leaf -- leaves only, never
    a composite or decorator -- by name) and
    ``vine_time`` (seconds spent with each vine as the current vine) and ``blackboard``
    (every port's blackboard key -> its value's text, as last reported).
    """

    def __init__(self, recent: int = 8) -> None:
        self.tree: dict[str, Any] | None = None
        self.nodes: dict[str, dict[str, Any]] = {}
        self.statuses: dict[str, str] = {}
        self.feedback: dict[str, str] = {}
        self.labels: dict[str, str] = {}
        self.paths: dict[str, str] = {}
        self.seq = 0
        self.t = 0.0
        self.t0: float | None = None
        self.status = "INVALID"
        self.mission: dict[str, Any] = {}
        self.events: list[dict[str, Any]] = []
        self.recent: deque[dict[str, Any]] = deque(maxlen=recent)
        self.path: list[list[float]] = []
        self.distance_m = 0.0
        self.stage_time: dict[str, float] = {}
        self.vine_time: dict[int, float] = {}
        self._from_events: dict[int, dict[str, Any]] = {}
        self._new: list[dict[str, Any]] = []
        self._stage: str | None = None
        self.vines: list[dict[str, Any]] = []
        self.summary: dict[str, Any] = {}
        self.blackboard: dict[str, str] = {}
        self.blackboard_keys: list[str] = []

    def feed(self, event: Event) -> dict[str, Any] | None:
        """:meth:`apply` for an event object."""
        return self.apply(event.to_dict())

    def apply(self, obj: dict[str, Any]) -> dict[str, Any] | None:
        """Fold one event dict in; return the frame it makes, if any."""
        kind = obj.get("kind")
        if kind == "tree":
            return self._tree(obj)
        if kind == "tick":
            return self._tick(obj)
        if kind == "mission":
            typed = typed_event(obj)
            event = self._mission_event(obj, typed)
            if isinstance(typed, RunEnded):
                return {"type": "ended", "t": event["t"], "status": typed.status, "reason": typed.reason, "event": event}
        return None

    # --- folding ------------------------------------------------------------------

    def _tree(self, obj: dict[str, Any]) -> dict[str, Any]:
        self.tree = obj
        self.nodes = {n["id"]: n for n in obj.get("nodes", [])}
        self.statuses = {node_id: "INVALID" for node_id in self.nodes}
        self.feedback = {node_id: "" for node_id in self.nodes}
        self.labels = {node_id: short_name(n["name"]) for node_id, n in self.nodes.items()}
        self.paths = {}
        for node_id, node in self.nodes.items():  # depth-first: parents come first
            parent = node.get("parent")
            self.paths[node_id] = f"{self.paths[parent]}/{self.labels[node_id]}" if parent in self.paths else self.labels[node_id]
        frame = {"type": "tree", **{k: v for k, v in obj.items() if k != "kind"}}
        frame["labels"], frame["paths"] = self.labels, self.paths
        self.blackboard = {}
        self.blackboard_keys = sorted({key for n in self.nodes.values() for key in (n.get("ports") or {}).values()})
        frame["blackboard_keys"] = self.blackboard_keys
        return frame

    def _mission_event(self, obj: dict[str, Any], typed: MissionEvent) -> dict[str, Any]:
        event = {
            "seq": self.seq + 1,
            "t": obj.get("t", self.t),
            "name": obj.get("name", ""),
            "source": obj.get("source", ""),
            "data": obj.get("data") or {},
        }
        event["text"] = describe_event(typed)
        event["level"] = "error" if isinstance(typed, Fault) else "warning" if isinstance(typed, Skipped) else ""
        self.events.append(event)
        self.recent.append(event)
        self._new.append(event)
        data = event["data"]
        vine_id = vine_id_of(data)
        if vine_id is None:
            return event
        entry = self._from_events.setdefault(vine_id, {"id": vine_id})
        if _number(data.get("x")) is not None and _number(data.get("y")) is not None:
            entry.setdefault("x", float(data["x"]))
            entry.setdefault("y", float(data["y"]))
        if isinstance(typed, VineConfirmed):
            entry["confirmed"] = True
        status = _EVENT_STATUS.get(type(typed))
        if status is not None and _RANK[status] >= _RANK.get(entry.get("status", "pending"), 0):
            entry["status"] = status
            if data.get("reason"):
                entry["reason"] = str(data["reason"])
        error = arrival_error_of(data)
        if error is not None and isinstance(typed, (Arrived, Scored)):
            entry["error_m"] = error
        return event

    def _tick(self, obj: dict[str, Any]) -> dict[str, Any]:
        t = float(obj.get("t", self.t))
        if self.t0 is None:
            self.t0 = t
        elif t > self.t:
            dt = t - self.t
            if self._stage is not None:
                self.stage_time[self._stage] = self.stage_time.get(self._stage, 0.0) + dt
            current = self._current_vine()
            if current is not None:
                self.vine_time[current] = self.vine_time.get(current, 0.0) + dt
        self.seq = int(obj.get("seq", self.seq + 1))
        self.t = t
        self.status = obj.get("status", "INVALID")
        nodes = obj.get("nodes") or []
        for node_id, status, feedback in nodes:
            self.statuses[node_id] = status
            self.feedback[node_id] = feedback
        self.mission = obj.get("mission") or {}
        changed = self.mission.get("blackboard")
        if isinstance(changed, dict):
            self.blackboard.update(changed)
        pose = self.mission.get("pose")
        if isinstance(pose, dict) and _number(pose.get("x")) is not None and _number(pose.get("y")) is not None:
            point = [float(pose["x"]), float(pose["y"])]
            if self.path:
                self.distance_m += math.hypot(point[0] - self.path[-1][0], point[1] - self.path[-1][1])
            if not self.path or point != self.path[-1]:
                self.path.append(point)
        tips = running_leaves(self.nodes, self.statuses)
        leaves = [i for i in tips if not self.nodes[i].get("children")]  # a decorator between two iterations is no stage
        self._stage = " + ".join(self.labels[i] for i in leaves) if leaves else None
        self.vines = self._merge_vines()
        self.summary = self._summarise(tips)
        frame = {
            "type": "tick",
            "seq": self.seq,
            "t": self.t,
            "status": self.status,
            "nodes": nodes,
            "mission": self.mission,
            "vines": self.vines,
            "summary": self.summary,
            "new_events": self._new,
            "recent_events": list(self.recent),
            "blackboard": [self.blackboard.get(key) for key in self.blackboard_keys],
        }
        self._new = []
        return frame

    # --- derived facts ------------------------------------------------------------

    def _merge_vines(self) -> list[dict[str, Any]]:
        merged: dict[int, dict[str, Any]] = {}
        for track in self.mission.get("tracks") or []:
            if isinstance(track, dict) and track.get("confirmed") and isinstance(track.get("id"), int):
                merged[track["id"]] = {"id": track["id"], "x": track.get("x"), "y": track.get("y"), "status": "pending", "confirmed": True}
        for vine_id, entry in self._from_events.items():
            merged.setdefault(vine_id, {"id": vine_id, "status": "pending"}).update(entry)
        records = self.mission.get("vines")
        if isinstance(records, dict):
            records = list(records.values())
        for record in records or []:
            record_id = vine_id_of(record) if isinstance(record, dict) else None
            if record_id is None:
                continue
            entry = merged.setdefault(record_id, {"id": record_id, "status": "pending"})
            for key in ("x", "y", "status", "reason"):
                if record.get(key) not in (None, ""):
                    entry[key] = record[key]
            error = arrival_error_of(record)
            if error is not None:
                entry["error_m"] = error
        for vine_id, entry in merged.items():
            if vine_id in self.vine_time:
                entry["time_s"] = self.vine_time[vine_id]
        return [merged[k] for k in sorted(merged)]

    def _current_vine(self) -> int | None:
        """The id of the shown ``current_vine`` (an id, or a vine/track object)."""
        current = self.mission.get("current_vine")
        if isinstance(current, dict):
            return vine_id_of(current)
        return current if isinstance(current, int) and not isinstance(current, bool) else None

    def _row_progress(self) -> tuple[float | None, float | None]:
        """(metres along the row from the first vine, row length) or Nones."""
        row, pose = self.mission.get("row"), self.mission.get("pose")
        if not isinstance(row, dict) or not isinstance(pose, dict):
            return None, None
        try:
            (px, py), (dx, dy) = row["point"], row["direction"]
            along = [(v["x"] - px) * dx + (v["y"] - py) * dy for v in self.vines if _number(v.get("x")) is not None]
            robot = (pose["x"] - px) * dx + (pose["y"] - py) * dy
        except (KeyError, TypeError, ValueError):
            return None, None
        if len(along) < 2:
            return None, None
        start, end = min(along), max(along)
        return robot - start, end - start

    def _summarise(self, tips: list[str]) -> dict[str, Any]:
        confirmed = sum(1 for v in self.vines if v.get("confirmed"))
        visited = sum(1 for v in self.vines if v.get("status") in VISITED)
        along, length = self._row_progress()
        if along is not None and length:
            progress = min(1.0, max(0.0, along / length))
        else:
            progress = visited / len(self.vines) if self.vines else 0.0
        row = self.mission.get("row")
        heading = None
        if isinstance(row, dict) and isinstance(row.get("direction"), list) and len(row["direction"]) == 2:
            heading = math.degrees(math.atan2(row["direction"][1], row["direction"][0]))
        current = self._current_vine()
        return {
            "elapsed_s": self.t - (self.t0 if self.t0 is not None else self.t),
            "current_vine": current,
            "row_heading_deg": heading,
            "confirmed": confirmed,
            "visited": visited,
            "pruned": sum(1 for v in self.vines if v.get("status") == "pruned"),
            "total": len(self.vines),
            "progress": progress,
            "along_m": along,
            "row_length_m": length,
            "distance_m": self.distance_m,
            "detections": len(self.mission.get("detections") or []),
            "active": [self.paths[i] for i in tips],
        }
