"""Generic leaves for demos, tests and glue: fixed outcomes, waiting, and blackboard values.

These leaves know nothing about vineyards. They let a tree be tried without a robot
(``trees/demo.yaml``), pin down tree semantics in tests, and do small jobs in real
missions (set a flag, compare a value, wait a moment on the mission clock).

* :class:`Succeed`, :class:`Fail`, :class:`Running` -- a fixed status every tick.
* :class:`Wait` -- RUNNING until ``duration`` seconds of the *mission* clock have
  passed (simulated time in the simulator, ROS time on the robot; never wall time).
* :class:`SetValue` -- write a literal (or a wired value) to an output port.
* :class:`CheckValue` -- SUCCESS when an input equals ``expected``, else FAILURE.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.runner.context import MissionContext

__all__ = ["Succeed", "Fail", "Running", "Wait", "SetValue", "CheckValue", "Scalar"]

Scalar = int | float | bool | str  # what a literal port value can be (tried in this order)


class Succeed(MissionLeaf):
    """Return SUCCESS on every tick."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        return Status.SUCCESS


class Fail(MissionLeaf):
    """Return FAILURE on every tick."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        return Status.FAILURE


class Running(MissionLeaf):
    """Return RUNNING on every tick (until a parent stops it)."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        return Status.RUNNING


class Wait(MissionLeaf):
    """Stay RUNNING until ``duration`` seconds of mission time have passed, then SUCCESS."""

    INPUT_PORTS = {
        "duration": PortInformation(float, required=True, description="seconds of mission time to wait"),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name=name, context=context, **kwargs)
        self._until = 0.0

    def initialise(self) -> None:
        self._until = self.context.now() + float(self.get_input("duration"))

    def update(self) -> Status:
        remaining = self._until - self.context.now()
        if remaining <= 0.0:
            self.feedback_message = "done"
            return Status.SUCCESS
        self.feedback_message = f"{remaining:.1f} s left"
        return Status.RUNNING


class SetValue(MissionLeaf):
    """Write ``value`` to the ``output`` port and return SUCCESS."""

    INPUT_PORTS = {"value": PortInformation(Scalar, required=True, description="the value to write")}
    OUTPUT_PORTS = {"output": PortInformation(Scalar, required=True, description="where the value goes")}

    def update(self) -> Status:
        self._set_output("output", self.get_input("value"))
        return Status.SUCCESS


class CheckValue(MissionLeaf):
    """SUCCESS when ``value`` equals ``expected``, FAILURE otherwise (or while ``value`` is unset)."""

    INPUT_PORTS = {
        "value": PortInformation(Scalar, required=True, description="the value to check (usually a {key})"),
        "expected": PortInformation(Scalar, required=True, description="what it must equal"),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    MAY_READ_UNSET = frozenset({"value"})

    def update(self) -> Status:
        if not self.blackboard_client.exists("value"):
            self.feedback_message = "no value yet"
            return Status.FAILURE
        value, expected = self.get_input("value"), self.get_input("expected")
        self.feedback_message = f"{value!r} {'==' if value == expected else '!='} {expected!r}"
        return Status.SUCCESS if value == expected else Status.FAILURE
