"""What the operator's controls mean to the leaves: jump-proof timers and confirmation.

The run's :class:`~vinum_bt.runner.operator.Operator` is ``context.operator``. Leaves
never implement the operator's pause or e-stop: the hold gate in front of the robot
(:mod:`vinum_bt.robot.gate`) holds every task and stops the mission clock, whatever
leaf runs. Two things here:

* :class:`MissionTimer` -- the seconds a leaf has *worked* on the mission clock. Held
  time is not on that clock at all (a pause never makes a goal time out), and a clock
  jump (a step backwards, or forwards by more than :data:`CLOCK_JUMP_S` between
  two ticks: an NTP step, a suspended laptop, a replayed bag looping), which would
  otherwise fire every timeout at once or, backwards, none ever.
* :class:`AwaitConfirmation` -- the autonomy level before each pruning: ``full`` goes
  straight on; ``supervised`` asks the operator and waits for ``confirm`` or ``skip``,
  and after ``timeout`` seconds of the operator's time (working mission seconds over
  the run's pace, :meth:`MissionContext.operator_seconds`: 15 s at ``--speed 5`` are
  75 mission seconds) applies ``on_timeout`` (``skip`` the vine, or
  ``proceed``). Every answer is journalled in the ledger before the tree acts on it.
"""

from __future__ import annotations

import enum
from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.mark import mark_vine
from vinum_bt.events import ConfirmRequested, Fault, OperatorDecision
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import VineStatus, VineTrack
from vinum_bt.validate import MAX_SECONDS, Range

__all__ = ["CLOCK_JUMP_S", "MissionTimer", "AwaitConfirmation", "Autonomy", "TimeoutPolicy"]

CLOCK_JUMP_S = 5.0  # a step of the mission clock larger than this between two ticks is a jump
Autonomy = enum.StrEnum("Autonomy", ["full", "supervised"])
"""The autonomy level: ``full`` (no confirmation) or ``supervised`` (wait for the operator)."""
TimeoutPolicy = enum.StrEnum("TimeoutPolicy", ["skip", "proceed"])
"""What an unanswered confirmation does when its time is up."""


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

    def advance(self) -> float | None:
        """Add the time since the last call; returns a jump left out, if any."""
        now = self.context.now()
        step, self._last = now - self._last, now
        if step < 0.0 or step > CLOCK_JUMP_S:
            return step
        self.elapsed += step
        return None


class AwaitConfirmation(MissionLeaf):
    """Before pruning: go on (full autonomy) or wait for the operator's confirm / skip."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine about to be pruned"),
        "book": PortInformation(VineBook, description="the row's vine book (a skipped vine is marked in it)"),
        "autonomy": PortInformation(Autonomy, description="full: no confirmation; supervised: wait for the operator", default_value=Autonomy.full),
        "timeout": PortInformation(float, description="seconds of the operator's time to wait for an answer (0 waits forever)", default_value=60.0),
        "on_timeout": PortInformation(TimeoutPolicy, description="without an answer in time: skip the vine, or proceed", default_value=TimeoutPolicy.skip),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    PORT_RANGES = {"timeout": Range(0.0, MAX_SECONDS)}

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
        self.emit(OperatorDecision(vine_id=vine.id, who=who, decision=decision, reason=reason))

    def update(self) -> Status:
        vine: VineTrack = self.get_input("vine")
        if self.get_input("autonomy") == Autonomy.full:
            self.feedback_message = "full autonomy: no confirmation"
            return Status.SUCCESS
        policy = self.get_input("on_timeout")
        operator = self.context.operator
        if self._asked is None:
            operator.ask(vine.id)
            self._asked = vine.id
            self.emit(ConfirmRequested(vine_id=vine.id, x=vine.x, y=vine.y, timeout=float(self.get_input("timeout")), on_timeout=policy))
        answer = operator.take_answer(vine.id)
        if answer is not None:
            self._asked = None
            return self._decide(vine, answer.what, answer.who, answer.reason)
        jump = self._timer.advance()
        if jump is not None:
            self.emit(Fault(stage="clock", vine_id=vine.id, reason=f"mission clock jumped by {jump:+.1f} s; not counted"))
        timeout = float(self.get_input("timeout"))
        waited = self.context.operator_seconds(self._timer.elapsed)
        if timeout > 0 and waited >= timeout:
            operator.withdraw(vine.id)
            self._asked = None
            reason = f"no answer within {timeout:g} s"
            return self._decide(vine, "confirm" if policy == "proceed" else "skip", "timeout", reason)
        left = f", {timeout - waited:.0f} s left" if timeout > 0 else ""
        self.context.show("confirm", {"vine_id": vine.id, "timeout_s": timeout or None, "left_s": max(0.0, timeout - waited) if timeout > 0 else None})
        self.feedback_message = f"waiting for the operator to confirm vine {vine.id}{left}"
        return Status.RUNNING

    def _decide(self, vine: VineTrack, what: str, who: str, reason: str) -> Status:
        self.context.show("confirm", None)
        self._journal(vine, who, what, reason)
        if what == "confirm":
            self.feedback_message = f"vine {vine.id} confirmed by {who}"
            return Status.SUCCESS
        why = f"skipped by {who}" + (f": {reason}" if reason else "")
        mark_vine(self, vine, self.get_input("book"), VineStatus.SKIPPED, why)
        self.feedback_message = f"vine {vine.id} {why}"
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if self._asked is not None:
            self.context.operator.withdraw(self._asked)
            self.context.show("confirm", None)
        self._asked = None
