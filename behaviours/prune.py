"""Pausing at the vine for the pruning arm, with the start written ahead to the ledger.

``PauseForPruning`` starts ``context.robot.prune(PruneRequest)`` and waits (RUNNING) for
the task: SUCCESS when the cycle is done, FAILURE when it fails, is cancelled or runs
past ``timeout`` working seconds (the task is then cancelled). For a robot without an
arm (the paper's Aliengo lab trials "pause for an automated task") set ``dwell`` to a
positive number of seconds: the leaf then simply stands for that long on the mission
clock instead of asking for a pruning cycle. Stopping the leaf cancels the cycle.

Write-ahead: when the run has a ledger, ``prune_started`` is committed *before*
``robot.prune()`` is called, so a process killed mid-cycle leaves a visible unfinished
cycle that the resumed row finishes (see :class:`vinum_bt.mission.ledger.RowLedger`).

While the operator holds the mission the hold gate (:mod:`vinum_bt.robot.gate`)
cancels the running cycle (the arm stops) and the leaf stays RUNNING; on release the
gate starts the cycle again from the beginning. Working time
(:class:`behaviours.operator.MissionTimer`) is on the mission clock, which stands still
while held, and leaves out clock jumps.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf, cancel_unfinished
from behaviours.operator import MissionTimer
from vinum_bt.events import Fault, Pruned, PruneStarted
from vinum_bt.robot.interface import PruneRequest
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import Task, TaskStatus
from vinum_bt.types import VineTrack

__all__ = ["PauseForPruning"]


class PauseForPruning(MissionLeaf):
    """Run a pruning cycle on the vine (or dwell) and wait until it is done."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine to prune"),
        "timeout": PortInformation(float, description="working seconds before the pruning cycle is cancelled and the leaf fails", default_value=120.0),
        "dwell": PortInformation(float, description="seconds to stand still instead of pruning (robots without an arm); 0 runs the arm", default_value=0.0),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._task: Task | None = None
        self._running = False
        self._timer = MissionTimer(context)

    def initialise(self) -> None:
        self._task = None
        self._running = False

    def _start(self, vine: VineTrack, dwell: float) -> None:
        self._timer.start()
        self._running = True
        if dwell <= 0:
            ledger = self.context.services.get("ledger")
            if ledger is not None:
                ledger.prune_started(vine.id, vine.x, vine.y, self.context.now())
            self._task = self.context.robot.prune(PruneRequest(vine.id, vine.x, vine.y))
        self.emit(PruneStarted(vine_id=vine.id, dwell=dwell))
        self.feedback_message = f"pruning vine {vine.id}" if dwell <= 0 else f"dwelling {dwell:g} s at vine {vine.id}"

    def _fail(self, vine: VineTrack, reason: str) -> Status:
        self.emit(Fault(stage="prune", vine_id=vine.id, reason=reason))
        self.feedback_message = reason
        return Status.FAILURE

    def update(self) -> Status:
        vine: VineTrack = self.get_input("vine")
        dwell = float(self.get_input("dwell"))
        if not self._running:
            self._start(vine, dwell)
            return Status.RUNNING
        jump = self._timer.advance()
        if jump is not None:
            self.emit(Fault(stage="clock", vine_id=vine.id, reason=f"mission clock jumped by {jump:+.1f} s; not counted"))
        elapsed = self._timer.elapsed
        if self._task is None:
            if elapsed < dwell:
                return Status.RUNNING
            self.emit(Pruned(vine_id=vine.id, duration=elapsed, dwell=True))
            return Status.SUCCESS
        status = self._task.status()
        if status is TaskStatus.SUCCEEDED:
            self.emit(Pruned(vine_id=vine.id, duration=elapsed, dwell=False, result=self._task.result()))
            self.feedback_message = f"vine {vine.id} pruned"
            return Status.SUCCESS
        if status.done:
            return self._fail(vine, f"pruning {status.value}: {self._task.result().get('message', '') or status.value}")
        if elapsed >= float(self.get_input("timeout")):
            self._task.cancel()
            return self._fail(vine, f"pruning timed out after {elapsed:.1f} s")
        feedback = self._task.feedback()
        if feedback.get("held"):
            self.feedback_message = f"held by the operator at vine {vine.id}: the cycle restarts on release"
            return Status.RUNNING
        phase = feedback.get("phase")
        self.feedback_message = f"pruning vine {vine.id}: {phase}" if phase else f"pruning vine {vine.id}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        cancel_unfinished(self._task)
        self._task = None
        self._running = False
