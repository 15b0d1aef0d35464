"""The robot port: the one contract every leaf talks to the robot through.

Three adapters implement it: the pybullet simulator
(:mod:`vinum_bt.robot.sim`), ROS 2 over rclpy (:mod:`vinum_bt.robot.ros2`) and
recorded bags (:mod:`vinum_bt.robot.replay`). Leaves receive a :class:`Robot` at
build time and never import an adapter.

Everything long-running is a :class:`~vinum_bt.tasks.Task`: ``navigate`` and
``prune`` return at once and the leaf polls ``status()`` on later ticks, so no tick
ever blocks. The port's data types live below it, beside :mod:`vinum_bt.types`:
:mod:`vinum_bt.tasks` (``Task``, ``TaskStatus``, ``ManualTask``) and
:mod:`vinum_bt.frames` (``RGBDFrame``), so perception and the leaves use them without
importing the robot layer.

Frames: ``base_pose`` is ``base_link`` in ``map`` (REP-105) as the robot itself
estimates it. ``RGBDFrame.T_map_camera`` maps points from the camera optical frame
(REP-103: z forward, x right, y down) to ``map``. Depth is float32 metres with NaN
where invalid; adapters convert (D435 16UC1 millimetres, ZED 32FC1 metres).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Self, runtime_checkable

from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.tasks import Task
from vinum_bt.types import Pose2D

__all__ = [
    "Clock",
    "Robot",
    "PruneRequest",
    "Steppable",
    "ClosesOnExit",
]


@runtime_checkable
class Clock(Protocol):
    """A source of time in seconds: simulated time in the simulator, ROS time on a robot."""

    def now(self) -> float:
        """Seconds since an arbitrary epoch; monotonic for the run."""
        ...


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
