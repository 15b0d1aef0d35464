"""The kinematic base: the goal follower's limits and stopping, and the error model's statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinum_bt.robot.profile import ErrorSpec, MotionSpec
from vinum_bt.robot.sim.base import KinematicBase
from vinum_bt.types import Pose2D, wrap_angle

MOTION = MotionSpec(max_speed=0.5, max_lateral_speed=0.2, max_turn_rate=0.6, goal_tolerance=0.03, yaw_tolerance=0.04, gain=1.5)


def _walk(base: KinematicBase, goal: Pose2D, dt: float = 0.05, limit: float = 200.0) -> float:
    base.set_goal(goal)
    t = 0.0
    while t < limit:
        if base.step(dt):
            return t
        t += dt
    raise AssertionError("the follower never arrived")


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(-4, 4),
    y=st.floats(-4, 4),
    yaw=st.floats(-math.pi, math.pi),
    start_yaw=st.floats(-math.pi, math.pi),
)
def test_follower_without_errors_stops_within_tolerance_and_limits(x: float, y: float, yaw: float, start_yaw: float) -> None:
    base = KinematicBase(Pose2D(0.0, 0.0, start_yaw), MOTION, ErrorSpec(), np.random.default_rng(0), noise=False)
    goal = Pose2D(x, y, yaw)
    dt = 0.05
    base.set_goal(goal)
    previous = base.believed
    for _ in range(20000):
        arrived = base.step(dt)
        now = base.believed
        # speed limits, in the body frame of the step
        c, s = math.cos(previous.yaw), math.sin(previous.yaw)
        dx, dy = now.x - previous.x, now.y - previous.y
        fwd, lat = c * dx + s * dy, -s * dx + c * dy
        assert abs(fwd) <= MOTION.max_speed * dt * 1.01 + 1e-9
        assert abs(lat) <= MOTION.max_lateral_speed * dt * 1.05 + 1e-9
        assert abs(wrap_angle(now.yaw - previous.yaw)) <= MOTION.max_turn_rate * dt + 1e-9
        previous = now
        if arrived:
            break
    else:
        raise AssertionError("never arrived")
    assert base.believed.distance_to(goal) <= MOTION.goal_tolerance + 1e-9
    assert abs(wrap_angle(base.believed.yaw - yaw)) <= MOTION.yaw_tolerance + 1e-9
    assert base.true == base.believed  # no error model: the estimate is the truth


def test_travel_time_respects_the_speed_limit() -> None:
    base = KinematicBase(Pose2D(0, 0, 0), MOTION, ErrorSpec(), np.random.default_rng(0), noise=False)
    t = _walk(base, Pose2D(5.0, 0.0, 0.0))
    assert t >= (5.0 - MOTION.goal_tolerance) / MOTION.max_speed


def test_estimate_drifts_from_truth_as_the_random_walk_predicts() -> None:
    """Walk 4 m straight, many times: the lateral error's spread is drift * sqrt(distance)."""
    drift, distance = 0.02, 4.0
    errors = ErrorSpec(drift_per_metre=drift)
    lateral, along = [], []
    for seed in range(200):
        base = KinematicBase(Pose2D(0, 0, 0), MOTION, errors, np.random.default_rng(seed))
        _walk(base, Pose2D(distance, 0.0, 0.0), dt=0.1)
        lateral.append(base.true.y - base.believed.y)
        along.append(base.true.x - base.believed.x)
    expected = drift * math.sqrt(distance)
    assert np.std(along) == pytest.approx(expected, rel=0.25)
    assert abs(np.mean(lateral)) < 3 * expected / math.sqrt(200)


def test_turning_on_the_spot_slips_as_the_random_walk_predicts() -> None:
    """Turn 1 rad on the spot, many times: the position slips turn_slip * sqrt(angle) per axis, the estimate stays put."""
    slip, angle = 0.03, 1.0
    errors = ErrorSpec(turn_slip_per_radian=slip, turn_heading_noise_per_radian=0.02)
    xs, yaws = [], []
    for seed in range(200):
        base = KinematicBase(Pose2D(0, 0, 0), MOTION, errors, np.random.default_rng(seed))
        _walk(base, Pose2D(0.0, 0.0, angle + MOTION.yaw_tolerance), dt=0.1)
        assert (base.believed.x, base.believed.y) == (0.0, 0.0)
        xs.append(base.true.x)
        yaws.append(base.true.yaw - base.believed.yaw)
    assert np.std(xs) == pytest.approx(slip * math.sqrt(angle), rel=0.25)
    assert np.std(yaws) == pytest.approx(0.02 * math.sqrt(angle), rel=0.25)


def test_turn_slip_leaves_the_walking_draws_as_they_were() -> None:
    """The turn slip draws from its own stream: the walking errors of a seed do not depend on it."""
    paths = []
    for turn_noise in (0.0, 1e-12):
        base = KinematicBase(Pose2D(0, 0, 0), MOTION, ErrorSpec(drift_per_metre=0.03, turn_heading_noise_per_radian=turn_noise), np.random.default_rng(7))
        _walk(base, Pose2D(1.0, 1.0, 1.2), dt=0.1)
        _walk(base, Pose2D(3.0, 1.0, 0.0), dt=0.1)
        paths.append(base.true)
    assert (paths[1].x, paths[1].y, paths[1].yaw) == pytest.approx((paths[0].x, paths[0].y, paths[0].yaw), abs=1e-9)


def test_scale_bias_makes_the_error_grow_with_distance() -> None:
    errors = ErrorSpec(scale_sigma=0.05)
    short, long = [], []
    for seed in range(100):
        for dist, out in ((1.0, short), (4.0, long)):
            base = KinematicBase(Pose2D(0, 0, 0), MOTION, errors, np.random.default_rng(seed))
            _walk(base, Pose2D(dist, 0.0, 0.0), dt=0.1)
            out.append(abs(base.true.x - base.believed.x))
    assert np.mean(long) / np.mean(short) == pytest.approx(4.0, rel=0.1)
    assert np.mean(long) == pytest.approx(0.05 * 4.0 * math.sqrt(2 / math.pi), rel=0.25)


def test_heading_bias_bends_the_true_path() -> None:
    errors = ErrorSpec(heading_bias_per_metre=0.05)
    ys = []
    for seed in range(100):
        base = KinematicBase(Pose2D(0, 0, 0), MOTION, errors, np.random.default_rng(seed))
        _walk(base, Pose2D(3.0, 0.0, 0.0), dt=0.1)
        ys.append(base.true.y)
        assert base.believed.y == pytest.approx(0.0, abs=MOTION.goal_tolerance)
    # heading grows as b*s, lateral offset b*s^2/2 at s = 3: std = 0.05 * 4.5
    assert np.std(ys) == pytest.approx(0.05 * 4.5, rel=0.25)


def test_stopping_cancels_the_goal() -> None:
    base = KinematicBase(Pose2D(0, 0, 0), MOTION, ErrorSpec(), np.random.default_rng(0), noise=False)
    base.set_goal(Pose2D(3, 0, 0))
    for _ in range(10):
        base.step(0.1)
    base.set_goal(None)
    here = base.believed
    assert base.step(0.1) is False and base.believed == here
