"""The simulated base: a kinematic goal follower and the error model of a walking robot.

The follower drives the robot's *own estimate* of its pose to the goal, as a real
locomotion controller does: in the base frame it commands a velocity proportional to
the remaining error, clipped to the profile's forward, lateral and turn limits, and it
stops as soon as the estimate is within ``goal_tolerance`` and ``yaw_tolerance``.

The error model sits where errors arise on a real legged robot: in odometry. The
estimate integrates the commanded motion exactly; the truth integrates the same
motion with

* a per-run scale bias ``1 + N(0, scale_sigma)`` (stride length misjudged),
* a per-run heading bias ``N(0, heading_bias_per_metre)`` radians per metre walked,
* a random walk of ``drift_per_metre`` metres and ``heading_noise_per_metre`` radians
  per square-root metre walked (foot slip),
* a random walk of ``turn_slip_per_radian`` metres and ``turn_heading_noise_per_radian``
  radians per square-root radian turned (the feet slip on a turn on the spot too).
  Its draws come from a stream of their own (spawned from the run's generator), so
  a profile without turn slip walks exactly the path it walked before the term
  existed.

So the robot believes it reached a goal that it truly missed, by an amount that grows
with the distance walked since its map was last consistent with what it sees. The
truth is only ever read by the scoring and the renderer.
"""

from __future__ import annotations

import math

import numpy as np

from vinum_bt.robot.profile import ErrorSpec, MotionSpec
from vinum_bt.types import Pose2D, wrap_angle

__all__ = ["KinematicBase"]


def _compose(pose: Pose2D, dx: float, dy: float, dyaw: float) -> Pose2D:
    mid = pose.yaw + 0.5 * dyaw
    c, s = math.cos(mid), math.sin(mid)
    return Pose2D(pose.x + c * dx - s * dy, pose.y + s * dx + c * dy, wrap_angle(pose.yaw + dyaw))


class KinematicBase:
    """The base's true pose, its believed pose, and the goal follower that moves both."""

    def __init__(self, start: Pose2D, motion: MotionSpec, errors: ErrorSpec, rng: np.random.Generator, *, noise: bool = True) -> None:
        self.motion = motion
        self.errors = errors
        self.rng = rng
        self.noise = noise
        self.true = start
        self.believed = start
        self.goal: Pose2D | None = None
        self.walked = 0.0
        self.scale = 1.0 + (rng.normal(0.0, errors.scale_sigma) if noise and errors.scale_sigma > 0 else 0.0)
        self.heading_bias = rng.normal(0.0, errors.heading_bias_per_metre) if noise and errors.heading_bias_per_metre > 0 else 0.0
        self._turn_rng = rng.spawn(1)[0]

    def set_goal(self, goal: Pose2D | None) -> None:
        """Walk to ``goal`` (None stops)."""
        self.goal = goal

    def remaining(self) -> float:
        """Distance from the believed pose to the goal (0 without a goal)."""
        return self.believed.distance_to(self.goal) if self.goal is not None else 0.0

    def _command(self, dt: float) -> tuple[float, float, float, bool]:
        goal, pose, m = self.goal, self.believed, self.motion
        assert goal is not None
        ex_w, ey_w = goal.x - pose.x, goal.y - pose.y
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        ex, ey = c * ex_w + s * ey_w, -s * ex_w + c * ey_w
        eyaw = wrap_angle(goal.yaw - pose.yaw)
        if math.hypot(ex, ey) <= m.goal_tolerance and abs(eyaw) <= m.yaw_tolerance:
            return 0.0, 0.0, 0.0, True
        vx, vy = m.gain * ex, m.gain * ey
        over = max(abs(vx) / m.max_speed, abs(vy) / m.max_lateral_speed, 1.0)
        vx, vy = vx / over, vy / over
        wz = max(-m.max_turn_rate, min(m.max_turn_rate, m.gain * eyaw))
        # never step past the goal in one step
        vx = math.copysign(min(abs(vx), abs(ex) / dt), vx)
        vy = math.copysign(min(abs(vy), abs(ey) / dt), vy)
        wz = math.copysign(min(abs(wz), abs(eyaw) / dt), wz)
        return vx * dt, vy * dt, wz * dt, False

    def step(self, dt: float) -> bool:
        """Advance ``dt`` seconds; True when the follower has just stopped at its goal."""
        if self.goal is None:
            return False
        dx, dy, dyaw, arrived = self._command(dt)
        if arrived:
            self.goal = None
            return True
        self.believed = _compose(self.believed, dx, dy, dyaw)
        dist = math.hypot(dx, dy)
        self.walked += dist
        e = self.errors
        tx, ty, tyaw = dx * self.scale, dy * self.scale, dyaw + self.heading_bias * dist
        if self.noise and dist > 0:
            root = math.sqrt(dist)
            tx += self.rng.normal(0.0, e.drift_per_metre * root) if e.drift_per_metre > 0 else 0.0
            ty += self.rng.normal(0.0, e.drift_per_metre * root) if e.drift_per_metre > 0 else 0.0
            tyaw += self.rng.normal(0.0, e.heading_noise_per_metre * root) if e.heading_noise_per_metre > 0 else 0.0
        if self.noise and dyaw != 0.0 and (e.turn_slip_per_radian > 0 or e.turn_heading_noise_per_radian > 0):
            root = math.sqrt(abs(dyaw))
            tx += self._turn_rng.normal(0.0, e.turn_slip_per_radian * root)
            ty += self._turn_rng.normal(0.0, e.turn_slip_per_radian * root)
            tyaw += self._turn_rng.normal(0.0, e.turn_heading_noise_per_radian * root)
        self.true = _compose(self.true, tx, ty, tyaw)
        return False
