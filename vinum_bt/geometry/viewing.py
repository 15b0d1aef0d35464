"""Pure geometry of looking at a vine from where the robot stands (used by the closed-loop leaves).

* :class:`PointMerger` merges the trunk detections of a few still frames into one
  point per object (a :class:`~vinum_bt.geometry.clustering.ClusterFilter` of radius
  0.15 m), dropping flicker (objects seen in fewer than half the frames) and far
  objects (far depth is noisy);
* :func:`half_fov` is a camera's horizontal half field of view, less a margin;
* :func:`staging_pose` is the pose ``back`` metres short of a goal along its heading;
* :func:`approach_geometry` recovers the offset ``d`` and the arm side an
  :class:`~vinum_bt.types.Approach` was computed with.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.types import Approach, Pose2D, RowSide, TrunkDetection

__all__ = ["MERGE_RADIUS", "PointMerger", "half_fov", "staging_pose", "approach_geometry"]

MERGE_RADIUS = 0.15
"""Metres: detections of one object over a few still frames lie well within this."""


class PointMerger:
    """One point per object over the frames added so far (see the module docstring)."""

    def __init__(self) -> None:
        self._filter = ClusterFilter(MERGE_RADIUS, 0)
        self.frames = 0

    def add(self, detections: Iterable[TrunkDetection]) -> None:
        """Merge one frame's detections."""
        self._filter.update_many(detections)
        self.frames += 1

    def points(self, here: Pose2D, max_range: float) -> list[tuple[float, float]]:
        """The merged objects seen in at least half the frames and within ``max_range`` of ``here``."""
        return [(t.x, t.y) for t in self._filter.tracks() if 2 * t.hits >= self.frames and math.hypot(t.x - here.x, t.y - here.y) <= max_range]


def half_fov(cx: float, width: float, fx: float, margin: float = 0.0) -> float:
    """The horizontal half field of view (radians) of a pinhole camera, to its nearer image edge, less ``margin``."""
    return math.atan2(min(cx, width - cx), fx) - margin


def staging_pose(goal: Pose2D, back: float) -> Pose2D:
    """The pose ``back`` metres short of ``goal`` along its heading, with its heading."""
    return Pose2D(goal.x - back * math.cos(goal.yaw), goal.y - back * math.sin(goal.yaw), goal.yaw)


def approach_geometry(approach: Approach) -> tuple[float, RowSide]:
    """The offset ``d`` (trunk to arm base, metres) and the arm side ``approach`` was computed with."""
    d = math.hypot(approach.arm_base[0] - approach.trunk[0], approach.arm_base[1] - approach.trunk[1])
    c, s = math.cos(approach.goal.yaw), math.sin(approach.goal.yaw)
    tx, ty = approach.trunk[0] - approach.arm_base[0], approach.trunk[1] - approach.arm_base[1]
    return d, RowSide.LEFT if c * ty - s * tx > 0 else RowSide.RIGHT
