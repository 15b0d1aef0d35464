"""Pure geometry of looking at a vine from where the robot stands (used by the closed-loop leaves).

* :class:`PointMerger` merges the trunk detections of a few still frames into one
  point per object (a :class:`~vinum_bt.geometry.clustering.ClusterFilter` of radius
  0.15 m), dropping flicker (objects seen in fewer than half the frames) and far
  objects (far depth is noisy), or keeping only the steady ones (seen in every frame,
  within a small spread);
* :func:`half_fov` is a camera's horizontal half field of view, less a margin;
* :func:`staging_pose` is the pose ``back`` metres short of a goal along its heading;
* :class:`CameraView` is where a robot's camera looks from its base (mount, yaw,
  usable half field of view, least range): :meth:`CameraView.sees` says whether it
  sees a point from a pose, :func:`view_turn` how far the base must turn on the spot
  to see one (close spacing: right after an arrival the next trunk stands beside the
  camera, outside its view);
* :func:`approach_geometry` recovers the offset ``d`` and the arm side an
  :class:`~vinum_bt.types.Approach` was computed with.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.types import Approach, Pose2D, RowSide, TrunkDetection, wrap_angle

__all__ = ["MERGE_RADIUS", "PointMerger", "half_fov", "staging_pose", "approach_geometry", "CameraView", "view_turn"]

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

    def points(self, here: Pose2D, max_range: float, steady: float | None = None) -> list[tuple[float, float]]:
        """The merged objects seen in at least half the frames and within ``max_range`` of ``here``.

        With ``steady`` (metres), only objects seen in every frame whose detections stay
        within that RMS spread of their mean: a trunk holds still, what relaxed
        thresholds pick out of fog or shadow wanders with the depth noise.
        """
        return [
            (t.x, t.y)
            for t in self._filter.tracks()
            if (2 * t.hits >= self.frames if steady is None else t.hits >= self.frames and t.spread <= steady) and math.hypot(t.x - here.x, t.y - here.y) <= max_range
        ]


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


@dataclass(frozen=True)
class CameraView:
    """A camera on a base: at ``xy`` (base frame, metres) looking ``yaw`` off the base's heading.

    It sees a point within ``half_fov`` (radians) of its axis and at least ``min_range``
    metres away (closer, a trunk's foot leaves the image and depth is poor).
    """

    xy: tuple[float, float]
    yaw: float
    half_fov: float
    min_range: float

    def sees(self, pose: Pose2D, point: tuple[float, float]) -> bool:
        """Whether the camera of a base at ``pose`` sees ``point`` (map frame)."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy = point[0] - pose.x, point[1] - pose.y
        rx, ry = c * dx + s * dy - self.xy[0], -s * dx + c * dy - self.xy[1]
        return abs(wrap_angle(math.atan2(ry, rx) - self.yaw)) <= self.half_fov and math.hypot(rx, ry) >= self.min_range


def view_turn(pose: Pose2D, point: tuple[float, float], camera: CameraView, largest: float = 1.2, step: float = 0.05, reach: float = 0.0) -> float | None:
    """The smallest turn on the spot (radians, positive to the left) after which ``camera`` sees ``point``.

    0 when it sees it already; turns are tried in ``step`` increments up to ``largest``
    either way (the smallest keeps the point at the edge of the view, the row beyond
    it inside); None when none does (the point is too close to the camera). With
    ``reach`` (metres), the point must be seen, after the same turn, from anywhere up
    to that much further along ``pose``'s heading too (negative: back along it): a walk
    that turns as it goes may stop anywhere in its controller's stopping band.
    """
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    spots = [(pose.x + f * reach * c, pose.y + f * reach * s) for f in ((0.0, 0.5, 1.0) if reach else (0.0,))]
    for k in range(int(round(largest / step)) + 1):
        for turn in (k * step, -k * step) if k else (0.0,):
            if all(camera.sees(Pose2D(x, y, pose.yaw + turn), point) for x, y in spots):
                return turn
    return None
