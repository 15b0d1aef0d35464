"""What the operator's controls mean to the leaves: holding, hold-aware timers, confirmation.

The run's :class:`~vinum_bt.mission.operator.Operator` lives in
``context.services["operator"]`` (``vinum run`` always makes one; a test may leave it
out, and then nothing ever holds). Three things here:

* :func:`holding` -- True while the operator has paused or e-stopped the mission. Leaves
  that drive the robot (``NavigateTo``, ``PauseForPruning``) cancel their running task
  while it is True and start it again afterwards, staying RUNNING: that is the
  leaf-safe pause, the tree carries on exactly where it was.
* :class:`MissionTimer` -- the seconds a leaf has *worked* on the mission clock. Time
  spent holding does not count (a pause never makes a goal time out), and neither does
  a clock jump (a step backwards, or forwards by more than :data:`CLOCK_JUMP_S` between
  two ticks: an NTP step, a suspended laptop, a replayed bag looping), which would
  otherwise fire every timeout at once or, backwards, none ever.
* :class:`AwaitConfirmation` -- the autonomy level before each pruning: ``full`` goes
  straight on; ``supervised`` asks the operator and waits for ``confirm`` or ``skip``,
  and after ``timeout`` working seconds applies ``on_timeout`` (``skip`` the vine, or
  ``proceed``). Every answer is journalled in the ledger before the tree acts on it.
"""

from __future__ import annotations

import enum

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.mark import mark_vine
from vinum_bt.errors import VinumError
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.mission.operator import Operator
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import VineStatus, VineTrack

__all__ = ["CLOCK_JUMP_S", "operator_of", "holding", "MissionTimer", "AwaitConfirmation", "Autonomy", "TimeoutPolicy"]

CLOCK_JUMP_S = 5.0  # a step of the mission clock larger than this between two ticks is a jump
Autonomy = enum.StrEnum("Autonomy", ["full", "supervised"])
"""The autonomy level: ``full`` (no confirmation) or ``supervised`` (wait for the operator)."""
TimeoutPolicy = enum.StrEnum("TimeoutPolicy", ["skip", "proceed"])
"""What an unanswered confirmation does when its time is up."""


def operator_of(context: MissionContext) -> Operator | None:
    """The run's operator, or None when the run has none."""
    return context.services.get("operator")


def holding(context: MissionContext) -> bool:
    """True while the operator holds the mission (paused or e-stopped)."""
    operator = operator_of(context)
    return operator is not None and operator.holding


class MissionTimer:
    """Working seconds on the mission clock, leaving out held time and clock jumps.

    Call :meth:`start` when the work starts and :meth:`advance` once per tick; it
    returns the size of a clock jump it just left out (so the leaf can report it), or
    None. :attr:`elapsed` is the working time so far.
    """

    def __init__(self, context: MissionContext) -> None:
        self.context = context
        self.elapsed = 0.0
        self._last = 0.0

    def start(self) -> None:
        """Start counting from zero now."""
        self.elapsed = 0.0
        self._last = self.context.now()

    def advance(self, counting: bool = True) -> float | None:
        """Add the time since the last call (when ``counting``); returns a jump left out, if any."""
        now = self.context.now()
        step, self._last = now - self._last, now
        if step < 0.0 or step > CLOCK_JUMP_S:
            return step
        if counting:
            self.elapsed += step
        return None


class AwaitConfirmation(MissionLeaf):
    """Before pruning: go on (full autonomy) or wait for the operator's confirm / skip."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine about to be pruned"),
        "book": PortInformation(VineBook, description="the row's vine book (a skipped vine is marked in it)"),
        "autonomy": PortInformation(Autonomy, description="full: no confirmation; supervised: wait for the operator", default_value=Autonomy.full),
        "timeout": PortInformation(float, description="working seconds to wait for an answer (0 waits forever)", default_value=60.0),
        "on_timeout": PortInformation(TimeoutPolicy, description="without an answer in time: skip the vine, or proceed", default_value=TimeoutPolicy.skip),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._timer = MissionTimer(context)
        self._asked: int | None = None

    def initialise(self) -> None:
        self._asked = None
        self._timer.start()

    def _journal(self, vine: VineTrack, who: str, decision: str, reason: str = "") -> None:
        ledger = self.context.services.get("ledger")
        if ledger is not None:
            ledger.decision(vine.id, who, decision, self.context.now(), reason)
        self.emit("operator_decision", vine_id=vine.id, who=who, decision=decision, reason=reason)

    def update(self) -> Status:
        vine: VineTrack = self.get_input("vine")
        if self.get_input("autonomy") == Autonomy.full:
            self.feedback_message = "full autonomy: no confirmation"
            return Status.SUCCESS
        policy = self.get_input("on_timeout")
        operator = operator_of(self.context)
        if operator is None:
            raise VinumError(f"{self.name}: autonomy 'supervised' needs an operator, and this run has none", hint="run it with `vinum run`, or set autonomy to full")
        if self._asked is None:
            operator.ask(vine.id)
            self._asked = vine.id
            self.emit("confirm_requested", vine_id=vine.id, x=vine.x, y=vine.y, timeout=float(self.get_input("timeout")), on_timeout=policy)
        answer = operator.take_answer(vine.id)
        if answer is not None:
            self._asked = None
            return self._decide(vine, answer.what, answer.who, answer.reason)
        jump = self._timer.advance(counting=not operator.holding)
        if jump is not None:
            self.emit("fault", stage="clock", vine_id=vine.id, reason=f"mission clock jumped by {jump:+.1f} s; not counted")
        timeout = float(self.get_input("timeout"))
        if timeout > 0 and self._timer.elapsed >= timeout:
            operator.withdraw(vine.id)
            self._asked = None
            reason = f"no answer within {timeout:g} s"
            return self._decide(vine, "confirm" if policy == "proceed" else "skip", "timeout", reason)
        left = f", {timeout - self._timer.elapsed:.0f} s left" if timeout > 0 else ""
        self.feedback_message = f"waiting for the operator to confirm vine {vine.id}{left}"
        return Status.RUNNING

    def _decide(self, vine: VineTrack, what: str, who: str, reason: str) -> Status:
        self._journal(vine, who, what, reason)
        if what == "confirm":
            self.feedback_message = f"vine {vine.id} confirmed by {who}"
            return Status.SUCCESS
        why = f"skipped by {who}" + (f": {reason}" if reason else "")
        mark_vine(self, vine, self.get_input("book"), VineStatus.SKIPPED, why)
        self.feedback_message = f"vine {vine.id} {why}"
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        operator = operator_of(self.context)
        if self._asked is not None and operator is not None:
            operator.withdraw(self._asked)
        self._asked = None
