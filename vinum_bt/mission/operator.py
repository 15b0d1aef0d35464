"""The operator's journal: pause, resume, e-stop and clear, into the ledger and the event stream.

The operator's state itself (:class:`~vinum_bt.runner.operator.Operator`) lives beside
the runner, below the leaves; this subscriber records what the operator did.
"""

from __future__ import annotations

from typing import Any

from vinum_bt.events import OperatorCommand
from vinum_bt.runner.operator import CONTROLS, Operator

__all__ = ["OperatorJournal"]


class OperatorJournal:
    """Event-stream subscriber: after each tick, journal and announce the operator's inputs.

    Pause, resume, e-stop and clear go into the ledger (when there is one, a
    :class:`~vinum_bt.mission.ledger.RowLedger`) and out as ``operator`` mission events;
    confirm and skip only as events (the leaf that acts on them journals them).
    """

    def __init__(self, operator: Operator, context: Any) -> None:
        self.operator = operator
        self.context = context

    def __call__(self, event: Any) -> None:
        if getattr(event, "kind", "") != "tick":
            return
        op = self.operator
        self.context.show("operator", {"paused": op.paused, "estopped": op.estopped, "waiting_for": op.waiting_for})
        for decision in self.operator.drain():
            ledger = self.context.services.get("ledger")
            if ledger is not None and decision.what in CONTROLS:
                ledger.decision(None, decision.who, decision.what, self.context.now(), decision.reason)
            self.context.emit(OperatorCommand(decision=decision.what, vine_id=decision.vine_id, reason=decision.reason), source=decision.who)
