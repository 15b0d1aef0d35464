"""Pausing at the vine for the pruning arm.

``PauseForPruning`` starts ``context.robot.prune(PruneRequest)`` and waits (RUNNING) for
the task: SUCCESS when the cycle is done, FAILURE when it fails, is cancelled or runs
past ``timeout`` mission seconds (the task is then cancelled). For a robot without an
arm (the paper's Aliengo lab trials "pause for an automated task") set ``dwell`` to a
positive number of seconds: the leaf then simply stands for that long on the mission
clock instead of asking for a pruning cycle. Stopping the leaf cancels the cycle.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.robot.interface import PruneRequest, Task, TaskStatus
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import VineTrack

__all__ = ["PauseForPruning"]


class PauseForPruning(MissionLeaf):
    """Run a pruning cycle on the vine (or dwell) and wait until it is done."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine to prune"),
        "timeout": PortInformation(float, description="mission seconds before the pruning cycle is cancelled and the leaf fails", default_value=120.0),
        "dwell": PortInformation(float, description="seconds to stand still instead of pruning (robots without an arm); 0 runs the arm", default_value=0.0),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._task: Task | None = None
        self._started: float | None = None

    def initialise(self) -> None:
        self._task = None
        self._started = None

    def update(self) -> Status:
        vine: VineTrack = self.get_input("vine")
        dwell = float(self.get_input("dwell"))
        now = self.context.now()
        if self._started is None:
            self._started = now
            if dwell <= 0:
                self._task = self.context.robot.prune(PruneRequest(vine.id, vine.x, vine.y))
            self.emit("prune_started", vine_id=vine.id, dwell=dwell)
            self.feedback_message = f"pruning vine {vine.id}" if dwell <= 0 else f"dwelling {dwell:g} s at vine {vine.id}"
            return Status.RUNNING
        elapsed = now - self._started
        if self._task is None:
            if elapsed < dwell:
                return Status.RUNNING
            self.emit("pruned", vine_id=vine.id, duration=elapsed, dwell=True)
            return Status.SUCCESS
        status = self._task.status()
        if status is TaskStatus.SUCCEEDED:
            self.emit("pruned", vine_id=vine.id, duration=elapsed, dwell=False, result=self._task.result())
            self.feedback_message = f"vine {vine.id} pruned"
            return Status.SUCCESS
        if status.done:
            reason = self._task.result().get("message", "") or status.value
            self.emit("fault", stage="prune", vine_id=vine.id, reason=f"pruning {status.value}: {reason}")
            self.feedback_message = f"pruning {status.value}: {reason}"
            return Status.FAILURE
        if elapsed >= float(self.get_input("timeout")):
            self._task.cancel()
            self.emit("fault", stage="prune", vine_id=vine.id, reason=f"pruning timed out after {elapsed:.1f} s")
            self.feedback_message = f"pruning timed out after {elapsed:.1f} s"
            return Status.FAILURE
        phase = self._task.feedback().get("phase")
        self.feedback_message = f"pruning vine {vine.id}: {phase}" if phase else f"pruning vine {vine.id}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self._task is not None and not self._task.status().done:
            self._task.cancel()
        self._task = None
