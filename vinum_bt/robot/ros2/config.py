"""The per-robot ROS 2 interface file: topics, encodings, frames and QoS.

``config/ros2/<robot>.yaml`` (``aliengo``: D435, ``hyqreal``: ZED) is a ROS 2
parameters file (``/**: ros__parameters: {...}``), so the same file configures the
executive three ways: loaded here for bag replay and the sim->bag writer, passed
to the node with ``--ros-args --params-file``, and overridden per value with
``-p camera.colour_topic:=...``. Nested keys become dotted parameter names.

:func:`load_ros2_config` reads the parameters with :class:`vinum_bt.validate.SectionReader`,
the reader every config file uses: every key of :data:`SCHEMA` by its type, numbers
within :data:`LIMITS`, names from :data:`CHOICES`, unknown keys refused with a 'did you
mean', every mistake reported as ``path:line:col``, so a typo in a topic key fails at
start-up rather than as a silent, never-arriving subscription.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError
from vinum_bt.resources import config_path
from vinum_bt.robot.ros2.mapping import COLOUR_ENCODINGS, DEPTH_ENCODINGS
from vinum_bt.validate import Range, SectionReader
from vinum_bt.yamlpos import PosDict, load_yaml

__all__ = ["SCHEMA", "QOS_PROFILES", "CHOICES", "Ros2Config", "load_ros2_config", "check_params"]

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

CHOICES: dict[str, Collection[str]] = {
    "camera.colour_encoding": COLOUR_ENCODINGS,
    "camera.depth_encoding": DEPTH_ENCODINGS,
    "camera.qos": QOS_PROFILES,
    "odom_qos": QOS_PROFILES,
}
"""The string parameters that name one of a few values."""

MAX_TEXT = 1000
"""The longest string parameter (a topic or frame name)."""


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


def _read(r: SectionReader, key: str, name: str) -> Any:
    """The parameter ``name`` (``key`` in ``r``'s section), read by its :data:`SCHEMA` type."""
    kind, limit = SCHEMA[name], LIMITS.get(name, Range())
    if name in CHOICES:
        return r.choice(key, CHOICES[name])
    if kind is int:
        return r.integer(key, low=0 if limit.low is None else int(limit.low), high=None if limit.high is None else int(limit.high))
    if kind is float:
        return r.number(key, low=limit.low, high=limit.high, positive=limit.positive)
    return r.text(key, max_length=MAX_TEXT)


def _read_params(root: SectionReader) -> tuple[dict[str, Any], dict[str, Position]]:
    """Every parameter of :data:`SCHEMA` from the ``ros__parameters`` mapping ``root`` reads, and where each is."""
    readers = {"": root}
    params: dict[str, Any] = {}
    where: dict[str, Position] = {}
    absent: set[str] = set()
    for name in SCHEMA:
        prefix, _, key = name.rpartition(".")
        if prefix not in readers:  # nested keys: one reader per section, 'camera' for 'camera.qos'
            parent, _, last = prefix.rpartition(".")
            before = len(root.problems)
            readers[prefix] = readers[parent].section(last, required=True)
            if len(root.problems) > before or parent in absent:
                absent.add(prefix)  # missing or not a mapping: said once, not once per key
        if prefix in absent:
            continue
        reader = readers[prefix]
        params[name] = _read(reader, key, name)
        where[name] = reader.data.pos_of(key)
    for reader in readers.values():
        reader.check_unknown()
    return params, where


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
    problems: list[Diagnostic] = []
    params, where = _read_params(SectionReader(section["ros__parameters"], "", problems, section.pos_of("ros__parameters")))
    if problems:
        raise VinumError(problems)
    return Ros2Config(params, str(path), where)


def check_params(values: Mapping[str, Any], where: Position) -> dict[str, Any]:
    """Dotted parameter values (the node's, after ``--ros-args -p name:=value``) checked as the file is.

    Every problem is reported at ``where`` (the command line), with the dotted name.
    """
    nested: dict[str, Any] = {}
    for name, value in values.items():
        *parents, key = name.split(".")
        node = nested
        for parent in parents:
            node = node.setdefault(parent, {})
        node[key] = value
    problems: list[Diagnostic] = []
    params, _ = _read_params(SectionReader.of(nested, "", problems, where))
    if problems:
        raise VinumError(problems)
    return params
