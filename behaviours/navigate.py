"""Walking to a goal without blocking: send it, poll it, time out, notice a stuck robot, back off.

``NavigateTo`` starts ``context.robot.navigate(goal)`` on its first tick and polls the
returned task on later ticks: SUCCESS when the robot reports the goal reached, FAILURE
when it reports failure or cancellation, when ``timeout`` working seconds pass, or when
the robot makes no progress (moves less than 5 cm and turns less than 0.05 rad) for
``stall_timeout`` working seconds -- stuck in mud or against a post. Times are counted
on the **mission** clock by a :class:`~behaviours.operator.MissionTimer` (simulated
time in the simulator, ROS time on the robot; held time and clock jumps left out).

Put it under ``retry`` for retries: each retry sends the goal again, after a backoff of
``backoff * 2**(n-1)`` working seconds (at most 30 s) following the n-th consecutive
failure towards the same vine (or goal), so a transient fault (an aborted goal, a
planner hiccup) gets time to clear.

While the operator holds the mission the hold gate (:mod:`vinum_bt.robot.gate`) holds
the goal and the mission clock: the leaf stays RUNNING and the goal goes out again on
release. Whenever the leaf is stopped while the goal is running -- a timeout, a
higher-priority branch, Ctrl-C -- it cancels the goal in ``terminate()``.

Events: ``goal_sent`` when the goal goes out, ``arrived`` (with the estimated pose and
the position error the robot itself believes) on success, ``fault`` on failure, on a
stall and on a clock jump.
"""

from __future__ import annotations

import math
from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf, cancel_unfinished
from behaviours.operator import MissionTimer
from vinum_bt.events import Arrived, Fault, GoalSent
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import Task, TaskStatus
from vinum_bt.types import Pose2D, VineTrack, wrap_angle
from vinum_bt.validate import MAX_SECONDS, Range

__all__ = ["NavigateTo"]

_PROGRESS_M = 0.05
_PROGRESS_RAD = 0.05
_MAX_BACKOFF = 30.0


class NavigateTo(MissionLeaf):
    """Send the base to ``goal`` and wait (RUNNING) until it arrives, fails, stalls or times out."""

    INPUT_PORTS = {
        "goal": PortInformation(Pose2D, description="where the base should go (map frame)"),
        "timeout": PortInformation(float, description="working seconds before the goal is cancelled and the leaf fails; 0 waits forever", default_value=60.0),
        "stall_timeout": PortInformation(float, description="working seconds without progress (5 cm or 0.05 rad) before the robot counts as stuck; 0 never", default_value=20.0),
        "backoff": PortInformation(float, description="seconds to wait before re-sending a goal that failed (doubling per consecutive failure, at most 30)", default_value=2.0),
        "vine": PortInformation(VineTrack, required=False, description="the vine this goal serves, named in the events (optional)"),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    PORT_RANGES = {"timeout": Range(0.0, MAX_SECONDS), "stall_timeout": Range(0.0, MAX_SECONDS), "backoff": Range(0.0, 30.0)}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._task: Task | None = None
        self._goal = Pose2D(0.0, 0.0)
        self._timer = MissionTimer(context)
        self._wait = 0.0
        self._progress_pose = Pose2D(0.0, 0.0)
        self._progress_at = 0.0
        self._failed_target: object = None
        self._failures = 0

    def _vine_id(self) -> int | None:
        return self.get_input("vine").id if self.blackboard_client.exists("vine") else None

    def _target(self) -> object:
        vine_id = self._vine_id()
        return ("vine", vine_id) if vine_id is not None else ("goal", self.get_input("goal"))

    def initialise(self) -> None:
        self._task = None
        self._timer.start()
        same = self._failures > 0 and self._target() == self._failed_target
        self._wait = min(_MAX_BACKOFF, float(self.get_input("backoff")) * 2 ** (self._failures - 1)) if same else 0.0

    def _send(self) -> None:
        self._goal = self.get_input("goal")
        self._task = self.context.robot.navigate(self._goal)
        self._progress_pose, self._progress_at = self.context.robot.base_pose(), self._timer.elapsed
        self.emit(GoalSent(vine_id=self._vine_id(), goal=self._goal))
        self.feedback_message = f"goal sent ({self._goal.x:.2f}, {self._goal.y:.2f})"

    def _fail(self, reason: str) -> Status:
        cancel_unfinished(self._task)
        target = self._target()
        self._failures = self._failures + 1 if target == self._failed_target else 1
        self._failed_target = target
        self.emit(Fault(stage="navigate", vine_id=self._vine_id(), reason=reason, attempt=self._failures))
        self.feedback_message = reason
        return Status.FAILURE

    def _stalled(self) -> bool:
        pose = self.context.robot.base_pose()
        moved = pose.distance_to(self._progress_pose) >= _PROGRESS_M or abs(wrap_angle(pose.yaw - self._progress_pose.yaw)) >= _PROGRESS_RAD
        if moved:
            self._progress_pose, self._progress_at = pose, self._timer.elapsed
            return False
        stall = float(self.get_input("stall_timeout"))
        return stall > 0 and self._timer.elapsed - self._progress_at >= stall

    def update(self) -> Status:
        jump = self._timer.advance()
        if jump is not None:
            self.emit(Fault(stage="clock", vine_id=self._vine_id(), reason=f"mission clock jumped by {jump:+.1f} s; not counted"))
        if self._timer.elapsed < self._wait:
            self.feedback_message = f"retrying in {self._wait - self._timer.elapsed:.1f} s (attempt {self._failures + 1})"
            return Status.RUNNING
        if self._task is None:
            self._send()
            return Status.RUNNING
        assert self._task is not None
        status = self._task.status()
        if status is TaskStatus.SUCCEEDED:
            pose = self.context.robot.base_pose()
            self.emit(
                Arrived(
                    vine_id=self._vine_id(),
                    goal=self._goal,
                    pose=pose,
                    position_error=pose.distance_to(self._goal),
                    heading_error=abs(wrap_angle(pose.yaw - self._goal.yaw)),
                    duration=self._timer.elapsed,
                )
            )
            self._failures, self._failed_target = 0, None
            self.feedback_message = "arrived"
            return Status.SUCCESS
        if status.done:
            return self._fail(f"goal {status.value}: {self._task.result().get('message', '') or status.value}")
        timeout = float(self.get_input("timeout"))
        if timeout > 0 and self._timer.elapsed - self._wait >= timeout:
            return self._fail(f"timed out after {self._timer.elapsed - self._wait:.1f} s")
        if self._stalled():
            return self._fail(f"stuck: no progress for {self._timer.elapsed - self._progress_at:.1f} s")
        feedback = self._task.feedback()
        if feedback.get("held"):
            self.feedback_message = "held by the operator: the goal goes out again on release"
            return Status.RUNNING
        remaining = feedback.get("distance_remaining")
        self.feedback_message = f"walking, {remaining:.2f} m to go" if isinstance(remaining, (int, float)) and math.isfinite(remaining) else "walking"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        cancel_unfinished(self._task)
        self._task = None
