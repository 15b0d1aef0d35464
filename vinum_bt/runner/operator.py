"""The operator's controls: pause/resume, an e-stop, and pruning confirmations.

One :class:`Operator` per run lives in ``context.operator``. Every input
channel drives the same object: the terminal (keys), the web dashboard (WebSocket
messages), ROS 2 (a SetBool service, Bool topics), and tests (direct calls). It is
thread-safe, because those channels run on their own threads, while the leaves read
it on the tick thread.

* **Pause** holds the mission: the run's :class:`~vinum_bt.robot.gate.HoldGate`
  cancels every running robot task, starts no new motion and stops the mission
  clock; on resume it sends the held tasks again, so the tree carries on where it was.
* **E-stop** holds like a pause until cleared and halts the robot at once (the
  robot's own hardware e-stop remains the real one).
* **Confirmation** (autonomy level ``supervised``): before each pruning the mission
  asks; the operator answers ``confirm`` or ``skip``; an unanswered request ends by the
  tree's timeout policy.

Every decision is journalled in the ledger when one is open, and published as a
mission event: a confirm or skip by :class:`behaviours.operator.AwaitConfirmation`
before it acts on it; pause, resume, e-stop and clear by
:class:`vinum_bt.mission.operator.OperatorJournal`, an
event-stream subscriber that takes the queued inputs (:meth:`Operator.drain`) on the
tick thread after every tick, so the ledger and the event stream are only ever
touched by that one thread.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Operator", "Decision", "CONTROLS", "DECISIONS"]

DECISIONS = ("confirm", "skip")
CONTROLS = ("pause", "resume", "estop", "clear_estop")


@dataclass(frozen=True)
class Decision:
    """One operator input: ``what`` (pause, resume, estop, clear_estop, confirm, skip)."""

    what: str
    vine_id: int | None = None
    who: str = "operator"
    reason: str = ""


class Operator:
    """Thread-safe operator state shared by the input channels and the leaves."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._paused = False
        self._estopped = False
        self._asked: int | None = None
        self._answers: dict[int, Decision] = {}
        self._listeners: list[Callable[[Decision], None]] = []
        self._queue: list[Decision] = []

    def listen(self, callback: Callable[[Decision], None]) -> None:
        """Call ``callback`` (from the input's thread) with every decision."""
        self._listeners.append(callback)

    # --- inputs (any thread) -------------------------------------------------------

    def apply(self, decision: Decision) -> None:
        """Apply one operator input; unknown inputs raise ValueError."""
        with self._lock:
            if decision.what == "pause":
                self._paused = True
            elif decision.what == "resume":
                self._paused = False
            elif decision.what == "estop":
                self._estopped = True
            elif decision.what == "clear_estop":
                self._estopped = False
            elif decision.what in DECISIONS:
                target = decision.vine_id if decision.vine_id is not None else self._asked
                if target is None:
                    raise ValueError(f"nothing is waiting for '{decision.what}'")
                decision = Decision(decision.what, target, decision.who, decision.reason)
                self._answers[target] = decision
            else:
                raise ValueError(f"unknown operator input '{decision.what}' (use pause, resume, estop, clear_estop, confirm, skip)")
            self._queue.append(decision)
        for listener in list(self._listeners):
            listener(decision)

    def pause(self, who: str = "operator") -> None:
        """Pause the mission (leaf-safe)."""
        self.apply(Decision("pause", who=who))

    def resume(self, who: str = "operator") -> None:
        """Resume a paused mission."""
        self.apply(Decision("resume", who=who))

    def estop(self, who: str = "operator") -> None:
        """Advisory e-stop: cancel all goals and hold."""
        self.apply(Decision("estop", who=who))

    def clear_estop(self, who: str = "operator") -> None:
        """Clear the advisory e-stop."""
        self.apply(Decision("clear_estop", who=who))

    def answer(self, what: str, vine_id: int | None = None, who: str = "operator") -> None:
        """Answer a confirmation request with ``confirm`` or ``skip``."""
        self.apply(Decision(what, vine_id, who))

    # --- reads (tick thread) -------------------------------------------------------

    @property
    def holding(self) -> bool:
        """True while paused or e-stopped: leaves must not drive the robot."""
        with self._lock:
            return self._paused or self._estopped

    @property
    def paused(self) -> bool:
        with self._lock:
            return self._paused

    @property
    def estopped(self) -> bool:
        with self._lock:
            return self._estopped

    @property
    def waiting_for(self) -> int | None:
        """The vine whose pruning awaits confirmation, if any."""
        with self._lock:
            return self._asked

    def drain(self) -> list[Decision]:
        """Every input applied since the last call, oldest first."""
        with self._lock:
            taken, self._queue = self._queue, []
            return taken

    def ask(self, vine_id: int) -> None:
        """Open a confirmation request for ``vine_id``."""
        with self._lock:
            self._asked = vine_id
            self._answers.pop(vine_id, None)

    def take_answer(self, vine_id: int) -> Decision | None:
        """The answer for ``vine_id`` once given (closing the request), else None."""
        with self._lock:
            decision = self._answers.pop(vine_id, None)
            if decision is not None and self._asked == vine_id:
                self._asked = None
            return decision

    def withdraw(self, vine_id: int) -> None:
        """Close an unanswered request (timed out or the tree moved on)."""
        with self._lock:
            if self._asked == vine_id:
                self._asked = None
            self._answers.pop(vine_id, None)
