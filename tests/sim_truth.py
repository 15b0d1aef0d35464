"""Ground truth in the mission's frame: where a world point lies in the robot's map (odometry) frame.

The mission works in the frame its odometry believes in, and the closed loop moves its
map with the drift it measures, so a position the mission reports (a suspected-missing
vine, a gap) is to be compared with the truth laid off from the believed pose at that
moment, not with world coordinates.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

__all__ = ["in_map", "MissionEvents"]


def in_map(robot: Any, x: float, y: float) -> tuple[float, float]:
    """The world point ``(x, y)`` in ``robot``'s map frame of now: its true offset from the base, laid off from the believed pose."""
    true = robot.true_pose()
    c, s = math.cos(true.yaw), math.sin(true.yaw)
    dx, dy = x - true.x, y - true.y
    return robot.base.believed.transform_point(c * dx + s * dy, -s * dx + c * dy)


class MissionEvents:
    """A subscriber that keeps the mission events and, for a world point ``truth``, where it lay in the map frame at each."""

    def __init__(self, robot: Any, truth: tuple[float, float] | None = None) -> None:
        self.robot = robot
        self.truth = truth
        self.events: list[Any] = []
        self._in_map: dict[int, tuple[float, float]] = {}

    def __call__(self, event: Any) -> None:
        if event.kind == "mission":
            self.events.append(event)
            if self.truth is not None:
                self._in_map[id(event)] = in_map(self.robot, *self.truth)

    def __iter__(self) -> Iterator[Any]:
        return iter(self.events)

    def truth_at(self, event: Any) -> tuple[float, float]:
        """``truth`` in the map frame at the moment of ``event``."""
        return self._in_map[id(event)]
