"""The per-robot ROS 2 interface file: topics, encodings, frames and QoS.

``config/ros2/<robot>.yaml`` (``aliengo``: D435, ``hyqreal``: ZED) is a ROS 2
parameters file (``/**: ros__parameters: {...}``), so the same file configures the
executive three ways: loaded here for bag replay and the sim->bag writer, passed
to the node with ``--ros-args --params-file``, and overridden per value with
``-p camera.colour_topic:=...``. Nested keys become dotted parameter names.

:func:`load_ros2_config` checks every key against :data:`SCHEMA` (name and type) and
reports mistakes as ``path:line:col``, so a typo in a topic key fails at start-up
rather than as a silent, never-arriving subscription.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.resources import config_path
from vinum_bt.robot.ros2.mapping import COLOUR_ENCODINGS, DEPTH_ENCODINGS
from vinum_bt.validate import Range, number_hint
from vinum_bt.yamlpos import PosDict, load_yaml

__all__ = ["SCHEMA", "QOS_PROFILES", "Ros2Config", "load_ros2_config"]

SCHEMA: dict[str, type] = {
    "robot": str,
    "frames.map": str,
    "frames.odom": str,
    "frames.base": str,
    "frames.camera": str,
    "camera.model": str,
    "camera.colour_topic": str,
    "camera.colour_encoding": str,
    "camera.depth_topic": str,
    "camera.depth_encoding": str,
    "camera.info_topic": str,
    "camera.qos": str,
    "camera.sync_slop": float,
    "tf_topic": str,
    "tf_static_topic": str,
    "odom_topic": str,
    "odom_qos": str,
    "navigation.action": str,
    "navigation.goal_topic": str,
    "navigation.behavior_tree": str,
    "navigation.arrive_tolerance": float,
    "navigation.server_timeout": float,
    "prune.action": str,
    "prune.server_timeout": float,
    "operator.pause_service": str,
    "operator.pause_topic": str,
    "operator.estop_topic": str,
    "tree_status_topic": str,
    "qos_depth": int,
}
"""Every parameter of the interface file and its type (dotted names)."""

LIMITS: dict[str, Range] = {
    "camera.sync_slop": Range(0.0, 10.0, positive=True),
    "navigation.arrive_tolerance": Range(0.0, 10.0, positive=True),
    "navigation.server_timeout": Range(0.0, 3600.0, positive=True),
    "prune.server_timeout": Range(0.0, 3600.0, positive=True),
    "qos_depth": Range(1, 10_000, integer=True),
}
"""The range of every numeric parameter (``docs/inputs.md``)."""

QOS_PROFILES = ("sensor_data", "reliable", "latched")
"""QoS names a ``*qos`` parameter may take: best-effort/volatile, reliable/volatile, reliable/transient-local."""


@dataclass(frozen=True)
class Ros2Config:
    """A validated interface file: ``params`` maps dotted names to values."""

    params: dict[str, Any]
    source: str = ""
    positions: dict[str, Position] = field(default_factory=dict, compare=False, repr=False)

    def __getitem__(self, name: str) -> Any:
        return self.params[name]

    def topic(self, name: str) -> str:
        """A topic parameter's value (relative names stay relative)."""
        return str(self.params[name])


def _flatten(data: PosDict, prefix: str, out: dict[str, Any], where: dict[str, Position], keys: dict[str, Position]) -> None:
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, PosDict):
            _flatten(value, f"{name}.", out, where, keys)
        else:
            out[name] = value
            where[name] = data.pos_of(key)
            keys[name] = data.key_pos_of(key)


def load_ros2_config(name_or_path: str | Path) -> Ros2Config:
    """Load ``config/ros2/<name>.yaml`` (or a path) and check it against :data:`SCHEMA`."""
    path = config_path("ros2", name_or_path)
    data = load_yaml(path)
    hint = "the file must be a ROS 2 params file: '/**:' then 'ros__parameters:' (see config/ros2/hyqreal.yaml)"
    if not isinstance(data, PosDict) or len(data) != 1:
        raise VinumError(f"{path}: expected one node section ('/**')", where=Position(str(path)), hint=hint)
    (node_key,) = data
    section = data[node_key]
    if not isinstance(section, PosDict) or not isinstance(section.get("ros__parameters"), PosDict):
        raise VinumError("missing 'ros__parameters' mapping", where=data.pos_of(node_key), hint=hint)
    params: dict[str, Any] = {}
    where: dict[str, Position] = {}
    keys: dict[str, Position] = {}
    _flatten(section["ros__parameters"], "", params, where, keys)
    problems = []
    for name, value in params.items():
        expected = SCHEMA.get(name)
        if expected is None:
            problems.append(Diagnostic(keys[name], f"unknown parameter '{name}'", closest(name, SCHEMA)))
            continue
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            params[name] = value = float(value)
        if name in LIMITS:
            problem = LIMITS[name].problem(value)
            if problem:
                problems.append(Diagnostic(where[name], f"'{name}' {problem}", number_hint(value)))
        elif not isinstance(value, expected) or isinstance(value, bool):
            problems.append(Diagnostic(where[name], f"'{name}' must be a {expected.__name__}, got {value!r}"[:200]))
        elif isinstance(value, str) and len(value) > 1000:
            problems.append(Diagnostic(where[name], f"'{name}' is {len(value)} characters long; at most 1000"))
    for name in SCHEMA:
        if name not in params:
            problems.append(Diagnostic(Position(str(path)), f"missing parameter '{name}'", "copy it from config/ros2/hyqreal.yaml"))
    checks: list[tuple[str, Collection[str]]] = [
        ("camera.colour_encoding", COLOUR_ENCODINGS),
        ("camera.depth_encoding", DEPTH_ENCODINGS),
        ("camera.qos", QOS_PROFILES),
        ("odom_qos", QOS_PROFILES),
    ]
    for name, allowed in checks:
        if name in params and isinstance(params[name], str) and params[name] not in allowed:
            problems.append(Diagnostic(where[name], f"'{name}' is {params[name]!r}", f"use one of {', '.join(allowed)}"))
    if problems:
        raise VinumError(problems)
    return Ros2Config(params, str(path), where)
