"""The robot port: the one contract every leaf talks to the robot through.

Three adapters implement it (DESIGN.md): the pybullet simulator
(:mod:`vinum_bt.robot.sim`), ROS 2 over rclpy (:mod:`vinum_bt.robot.ros2`) and
recorded bags (:mod:`vinum_bt.robot.replay`). Leaves receive a :class:`Robot` at
build time and never import an adapter.

Everything long-running is a :class:`Task`: ``navigate`` and ``prune`` return at once
and the leaf polls ``status()`` on later ticks, so no tick ever blocks.

Frames: ``base_pose`` is ``base_link`` in ``map`` (REP-105) as the robot itself
estimates it. ``RGBDFrame.T_map_camera`` maps points from the camera optical frame
(REP-103: z forward, x right, y down) to ``map``. Depth is float32 metres with NaN
where invalid; adapters convert (D435 16UC1 millimetres, ZED 32FC1 metres).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, Protocol, Self, runtime_checkable

import numpy as np

from vinum_bt.robot.profile import RobotProfile
from vinum_bt.types import Pose2D

__all__ = [
    "Clock",
    "TaskStatus",
    "Task",
    "RGBDFrame",
    "Robot",
    "PruneRequest",
    "ManualTask",
    "Steppable",
    "ClosesOnExit",
]


@runtime_checkable
class Clock(Protocol):
    """A source of time in seconds: simulated time in the simulator, ROS time on a robot."""

    def now(self) -> float:
        """Seconds since an arbitrary epoch; monotonic for the run."""
        ...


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


@dataclass(frozen=True)
class RGBDFrame:
    """One synchronised colour + aligned depth frame with its calibration and pose.

    ``rgb`` is HxWx3 uint8 (RGB order), ``depth`` HxW float32 metres (NaN invalid),
    ``K`` the 3x3 intrinsics, ``distortion`` the plumb-bob coefficients (k1 k2 p1 p2 k3),
    ``T_map_camera`` the 4x4 pose of the camera optical frame in ``map`` at ``stamp``.
    ``segmentation`` is optional ground truth (simulator only; never used by perception
    at run time, only by dataset export and tests).
    """

    stamp: float
    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_map_camera: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))
    frame_id: str = "camera_color_optical_frame"
    segmentation: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of the images."""
        return (int(self.depth.shape[0]), int(self.depth.shape[1]))


@dataclass(frozen=True)
class PruneRequest:
    """What the pruning arm is asked to work on: a vine id and its trunk position."""

    vine_id: int
    x: float
    y: float
    z: float = 0.0


@runtime_checkable
class Robot(Protocol):
    """The robot port. Every method returns promptly; long work is a :class:`Task`."""

    @property
    def clock(self) -> Clock:
        """The robot's clock (simulated time, ROS time, a bag's time)."""
        ...

    @property
    def profile(self) -> RobotProfile:
        """What the robot is: its arm, camera, motion limits."""
        ...

    def frame(self) -> RGBDFrame | None:
        """The newest synchronised RGB-D frame, or None while none has arrived."""
        ...

    def base_pose(self) -> Pose2D:
        """``base_link`` in ``map`` as the robot estimates it (never ground truth)."""
        ...

    def navigate(self, goal: Pose2D) -> Task:
        """Start walking to ``goal``; a new goal pre-empts the previous one."""
        ...

    def prune(self, vine: PruneRequest) -> Task:
        """Start a pruning cycle on ``vine`` (or a dwell when the robot has no arm)."""
        ...

    def halt(self) -> None:
        """Cancel every running task and stand still."""
        ...

    def close(self) -> None:
        """Cancel what still runs and release everything the adapter holds; idempotent."""
        ...


class ClosesOnExit:
    """Mixin of the adapters: ``with robot:`` closes the robot however the block ends."""

    def close(self) -> None:
        raise NotImplementedError(f"{type(self).__name__} must define close()")

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@runtime_checkable
class Steppable(Protocol):
    """An adapter whose time the runner drives (the simulator, bag replay).

    The runner calls ``advance(dt)`` between ticks instead of sleeping, so a headless
    simulated mission runs as fast as the CPU allows on simulated time.
    """

    def advance(self, dt: float) -> None:
        """Move simulated time forward by ``dt`` seconds."""
        ...
