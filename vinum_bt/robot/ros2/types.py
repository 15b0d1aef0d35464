"""ROS 2 Jazzy message types without ROS: a rosbags typestore with our extra interfaces.

The bag tools (:mod:`vinum_bt.robot.replay`, :mod:`vinum_bt.robot.ros2.record`, the
sim->bag writer) and the tests build and read real ROS 2 messages with the
``rosbags`` package. Its Jazzy typestore knows the standard messages (sensor_msgs,
geometry_msgs, tf2_msgs, visualization_msgs, ...) but not services or actions, and
not Nav2's. :func:`jazzy_typestore` adds, from their interface text in
``vinum_bt/robot/ros2/action/``:

* ``nav2_msgs/action/NavigateToPose`` (the goal the adapter sends Nav2),
* ``vinum_interfaces/action/PruneVine`` (the pruning arm's action, ours),
* ``std_srvs/srv/SetBool`` (the pause/resume service).

An action ``pkg/action/A`` becomes the messages ROS 2's rosidl generates for it
(``A_Goal``, ``A_Result``, ``A_Feedback`` and the wire types ``A_SendGoal_Request``,
``A_SendGoal_Response``, ``A_GetResult_Request``, ``A_GetResult_Response``,
``A_FeedbackMessage``), so every byte the adapter exchanges with an action server
can be serialised to CDR here and compared.

:class:`TypestoreFactory` builds messages by type name; it is the offline twin of the
adapter's rclpy factory, so :mod:`vinum_bt.robot.ros2.mapping` is one set of
functions for both.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = [
    "NAVIGATE_TO_POSE",
    "PRUNE_VINE",
    "SET_BOOL",
    "INTERFACE_DIR",
    "action_types",
    "service_types",
    "jazzy_typestore",
    "TypestoreFactory",
]

NAVIGATE_TO_POSE = "nav2_msgs/action/NavigateToPose"
PRUNE_VINE = "vinum_interfaces/action/PruneVine"
SET_BOOL = "std_srvs/srv/SetBool"

INTERFACE_DIR = Path(__file__).resolve().parent / "action"

_INTERFACE_FILES = {
    NAVIGATE_TO_POSE: "NavigateToPose.action",
    PRUNE_VINE: "PruneVine.action",
    SET_BOOL: "SetBool.srv",
}


def _sections(text: str, count: int, name: str) -> list[str]:
    parts = [p for p in _strip_comment_lines(text).split("\n---\n")]
    if len(parts) != count:
        raise ValueError(f"{name}: expected {count} sections separated by '---', found {len(parts)}")
    return parts


def _strip_comment_lines(text: str) -> str:
    lines = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
    return "\n" + "\n".join(lines) + "\n"


def action_types(name: str, text: str) -> dict[str, Any]:
    """The rosbags type definitions rosidl would generate for action ``name`` (``pkg/action/A``)."""
    goal, result, feedback = _sections(text, 3, name)
    uuid = "unique_identifier_msgs/msg/UUID"
    defs: dict[str, Any] = {}
    for suffix, body in (("Goal", goal), ("Result", result), ("Feedback", feedback)):
        defs.update(get_types_from_msg(body, f"{name}_{suffix}"))
    wire = {
        "SendGoal_Request": f"{uuid} goal_id\n{name}_Goal goal\n",
        "SendGoal_Response": "bool accepted\nbuiltin_interfaces/msg/Time stamp\n",
        "GetResult_Request": f"{uuid} goal_id\n",
        "GetResult_Response": f"int8 status\n{name}_Result result\n",
        "FeedbackMessage": f"{uuid} goal_id\n{name}_Feedback feedback\n",
    }
    for suffix, body in wire.items():
        defs.update(get_types_from_msg(body, f"{name}_{suffix}"))
    return defs


def service_types(name: str, text: str) -> dict[str, Any]:
    """The rosbags type definitions of service ``name`` (``pkg/srv/S``): ``S_Request``, ``S_Response``."""
    request, response = _sections(text, 2, name)
    defs: dict[str, Any] = {}
    for suffix, body in (("Request", request), ("Response", response)):
        # rosbags' msg parser files every name that is not msg/action under msg/; rename it back
        (parsed,) = get_types_from_msg(body, f"{name}_{suffix}").values()
        defs[f"{name}_{suffix}"] = parsed
    return defs


@functools.lru_cache(maxsize=1)
def jazzy_typestore() -> Typestore:
    """The ROS 2 Jazzy typestore plus NavigateToPose, PruneVine and SetBool (built once)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    for name, filename in _INTERFACE_FILES.items():
        text = (INTERFACE_DIR / filename).read_text(encoding="utf-8")
        maker = service_types if "/srv/" in name else action_types
        store.register(maker(name, text))
    return store


class TypestoreFactory:
    """Builds rosbags messages by ROS type name, filling unset fields with their zero value.

    ``factory("geometry_msgs/msg/Point", x=1.0)`` returns a Point with ``y == z == 0``,
    as an rclpy message constructor would, so the mapping functions may leave out
    fields they do not use. ``serialize``/``deserialize`` turn messages into CDR bytes.
    """

    def __init__(self, store: Typestore | None = None) -> None:
        self.store = store or jazzy_typestore()

    def __call__(self, typename: str, **fields: Any) -> Any:
        cls = self.store.types[typename]
        _, members = self.store.fielddefs[typename]
        values = {}
        for member, desc in members:
            values[member] = fields.pop(member) if member in fields else self._zero(desc)
        if fields:
            raise TypeError(f"{typename} has no field(s) {', '.join(sorted(fields))}")
        return cls(**values)

    def constant(self, typename: str, name: str) -> Any:
        """The value of constant ``name`` of ``typename`` (e.g. GoalStatus.STATUS_SUCCEEDED)."""
        return getattr(self.store.types[typename], name)

    def serialize(self, message: Any, typename: str) -> bytes:
        """CDR bytes of ``message`` (what goes on the wire and into a rosbag2)."""
        return bytes(self.store.serialize_cdr(message, typename))

    def deserialize(self, data: bytes, typename: str) -> Any:
        """The message encoded in CDR ``data``."""
        return self.store.deserialize_cdr(data, typename)

    def _zero(self, desc: tuple[Any, Any]) -> Any:
        kind, detail = desc
        kind = int(kind)
        if kind == 1:  # BASE: (type, max string length)
            return _BASE_ZERO.get(detail[0], 0)
        if kind == 2:  # NAME: a nested message
            return self(detail)
        # ARRAY (3): ((elem desc), length); SEQUENCE (4): ((elem desc), bound)
        elem, length = detail
        elem_kind = int(elem[0])
        if elem_kind == 1 and elem[1][0] in _NUMPY:
            return np.zeros(length if kind == 3 else 0, dtype=_NUMPY[elem[1][0]])
        return [self._zero(elem) for _ in range(length)] if kind == 3 else []


_BASE_ZERO: dict[str, Any] = {"bool": False, "string": "", "float32": 0.0, "float64": 0.0}
_NUMPY = {
    "bool": np.bool_,
    "byte": np.uint8,
    "char": np.uint8,
    "int8": np.int8,
    "uint8": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}
