"""Robot tasks: the handle a leaf polls for anything long-running (a goal, a pruning cycle).

The robot port (:mod:`vinum_bt.robot.interface`) returns a :class:`Task` from
``navigate`` and ``prune``; a leaf polls ``status()`` on later ticks, so no tick ever
blocks. :class:`ManualTask` is the task adapters hand out for their own work.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, Protocol

__all__ = ["TaskStatus", "Task", "ManualTask"]


class TaskStatus(str, enum.Enum):
    """Where a long-running robot task stands (the shape of a ROS 2 action goal)."""

    PENDING = "pending"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def done(self) -> bool:
        """True once the task will never change status again."""
        return self in (TaskStatus.SUCCEEDED, TaskStatus.FAILED, TaskStatus.CANCELLED)


class Task(Protocol):
    """A handle on something the robot is doing: a goal, a pruning cycle."""

    def status(self) -> TaskStatus:
        """The current status; cheap, never blocks."""
        ...

    def feedback(self) -> dict[str, Any]:
        """The newest feedback (for a goal: distance remaining; for pruning: phase)."""
        ...

    def result(self) -> dict[str, Any]:
        """Once done: ``{"code": int, "message": str, ...}``; ``{}`` before."""
        ...

    def cancel(self) -> None:
        """Ask the robot to stop this task; the status becomes CANCELLED when it has."""
        ...


@dataclass
class ManualTask:
    """A :class:`Task` whose owner sets the status: used by adapters for their own tasks.

    The simulator advances it from its physics step; the ROS 2 adapter from action
    client callbacks. ``cancel()`` records the request and, unless the owner supplies
    an ``on_cancel`` hook that takes care of it, cancels at once.
    """

    _status: TaskStatus = TaskStatus.PENDING
    _feedback: dict[str, Any] = field(default_factory=dict)
    _result: dict[str, Any] = field(default_factory=dict)
    on_cancel: Any = None
    cancel_requested: bool = False

    def status(self) -> TaskStatus:
        return self._status

    def feedback(self) -> dict[str, Any]:
        return dict(self._feedback)

    def result(self) -> dict[str, Any]:
        return dict(self._result)

    def cancel(self) -> None:
        if self._status.done:
            return
        self.cancel_requested = True
        if self.on_cancel is not None:
            self.on_cancel(self)
        else:
            self.finish(TaskStatus.CANCELLED, code=0, message="cancelled")

    def set_active(self, **feedback: Any) -> None:
        """Mark the task active and replace its feedback."""
        if not self._status.done:
            self._status = TaskStatus.ACTIVE
            self._feedback = dict(feedback)

    def finish(self, status: TaskStatus, code: int = 0, message: str = "", **extra: Any) -> None:
        """End the task with ``status`` and a result; later calls are ignored."""
        if self._status.done:
            return
        self._status = status
        self._result = {"code": code, "message": message, **extra}
