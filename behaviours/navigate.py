"""Walking to a goal without blocking: send it, poll it, time out, cancel on interruption.

``NavigateTo`` starts ``context.robot.navigate(goal)`` on its first tick and polls the
returned task on later ticks: SUCCESS when the robot reports the goal reached, FAILURE
when it reports failure or cancellation, or when ``timeout`` **mission** seconds pass
(measured on the robot's clock, so a simulated run times out in simulated time; py_trees'
own ``timeout`` decorator counts wall-clock seconds). Whenever the leaf is stopped
while the goal is running - a timeout, a higher-priority branch, Ctrl-C - it cancels
the goal in ``terminate()``. Put it under ``retry`` for retries: each retry sends the goal
again.

Events: ``goal_sent`` when the goal goes out, ``arrived`` (with the estimated pose and
the position error the robot itself believes) on success, ``fault`` on failure.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.robot.interface import Task, TaskStatus
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import Pose2D, VineTrack, wrap_angle

__all__ = ["NavigateTo"]


class NavigateTo(MissionLeaf):
    """Send the base to ``goal`` and wait (RUNNING) until it arrives, fails or times out."""

    INPUT_PORTS = {
        "goal": PortInformation(Pose2D, description="where the base should go (map frame)"),
        "timeout": PortInformation(float, description="mission seconds before the goal is cancelled and the leaf fails; 0 waits forever", default_value=60.0),
        "vine": PortInformation(VineTrack, required=False, description="the vine this goal serves, named in the events (optional)"),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._task: Task | None = None
        self._goal = Pose2D(0.0, 0.0)
        self._sent_at = 0.0

    def _vine_id(self) -> int | None:
        return self.get_input("vine").id if self.blackboard_client.exists("vine") else None

    def initialise(self) -> None:
        self._task = None

    def update(self) -> Status:
        if self._task is None:
            self._goal = self.get_input("goal")
            self._task = self.context.robot.navigate(self._goal)
            self._sent_at = self.context.now()
            self.emit("goal_sent", vine_id=self._vine_id(), goal=self._goal)
            self.feedback_message = f"goal sent ({self._goal.x:.2f}, {self._goal.y:.2f})"
            return Status.RUNNING
        status = self._task.status()
        if status is TaskStatus.SUCCEEDED:
            pose = self.context.robot.base_pose()
            self.emit(
                "arrived",
                vine_id=self._vine_id(),
                goal=self._goal,
                pose=pose,
                position_error=pose.distance_to(self._goal),
                heading_error=abs(wrap_angle(pose.yaw - self._goal.yaw)),
                duration=self.context.now() - self._sent_at,
            )
            self.feedback_message = "arrived"
            return Status.SUCCESS
        if status.done:
            reason = self._task.result().get("message", "") or status.value
            self.emit("fault", stage="navigate", vine_id=self._vine_id(), reason=f"goal {status.value}: {reason}")
            self.feedback_message = f"goal {status.value}: {reason}"
            return Status.FAILURE
        waited = self.context.now() - self._sent_at
        timeout = float(self.get_input("timeout"))
        if timeout > 0 and waited >= timeout:
            self._task.cancel()
            self.emit("fault", stage="navigate", vine_id=self._vine_id(), reason=f"timed out after {waited:.1f} s")
            self.feedback_message = f"timed out after {waited:.1f} s"
            return Status.FAILURE
        remaining = self._task.feedback().get("distance_remaining")
        self.feedback_message = f"walking, {remaining:.2f} m to go" if isinstance(remaining, (int, float)) else "walking"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self._task is not None and not self._task.status().done:
            self._task.cancel()
        self._task = None
