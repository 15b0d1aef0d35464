"""Helpers for the tree tests (no tests here): a robot whose clock the test moves."""

from __future__ import annotations

from vinum_bt.robot.profile import RobotProfile
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import Pose2D


class ManualClock:
    """Mission time that only moves when the test says so."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class ClockRobot:
    """The smallest robot port the generic leaves need: a clock (it never moves)."""

    def __init__(self) -> None:
        self.clock = ManualClock()
        self.profile = RobotProfile("test", 0.9, (0.0, 0.0))

    def frame(self):
        return None

    def base_pose(self) -> Pose2D:
        return Pose2D(0.0, 0.0, 0.0)

    def halt(self) -> None:
        pass


def make_context() -> MissionContext:
    """A fresh context around a :class:`ClockRobot`."""
    return MissionContext(robot=ClockRobot())
