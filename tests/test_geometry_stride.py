"""The stride scale: learned from each walk's measured drift, it commands walks that land where they were aimed."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.geometry.stride import MIN_WALK, StrideScale

heading = st.floats(-math.pi, math.pi, allow_nan=False)
true_scale = st.floats(0.8, 1.2)
walk_length = st.floats(0.5, 2.0)


def _walk(theta: float, length: float) -> tuple[float, float]:
    return (length * math.cos(theta), length * math.sin(theta))


def _drift(walk: tuple[float, float], s: float) -> tuple[float, float]:
    """What the landmarks measure when the robot truly walks ``s`` times what its odometry counts."""
    return ((1.0 - s) * walk[0], (1.0 - s) * walk[1])


@given(s=true_scale, walks=st.lists(st.tuples(heading, walk_length), min_size=8, max_size=20))
def test_walks_with_a_steady_stride_bias_teach_the_true_scale(s, walks):
    stride = StrideScale()
    for theta, length in walks:
        walk = _walk(theta, length)
        stride = stride.learned(walk, _drift(walk, s))
    walked = sum(length for _, length in walks)
    # the prior is worth 1 m at s = 1: the estimate is the walked share of the way from 1 to s
    assert stride.scale == pytest.approx(1.0 + (s - 1.0) * walked / (1.0 + walked), abs=1e-9)
    assert abs(stride.scale - s) <= abs(1.0 - s) / (1.0 + walked) + 1e-9


@given(walks=st.lists(st.tuples(heading, walk_length), max_size=10))
def test_walks_without_drift_keep_the_odometry_as_it_counts(walks):
    stride = StrideScale()
    for theta, length in walks:
        stride = stride.learned(_walk(theta, length), (0.0, 0.0))
    assert stride.scale == pytest.approx(1.0)
    assert stride.command((0.7, -0.2)) == pytest.approx((0.7, -0.2))


@given(theta=heading, length=st.floats(0.0, MIN_WALK * 0.99), drift=st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)))
def test_a_short_walk_teaches_nothing(theta, length, drift):
    stride = StrideScale().learned(_walk(0.3, 1.0), _drift(_walk(0.3, 1.0), 0.9))
    assert stride.learned(_walk(theta, length), drift) == stride


@given(theta=heading, length=walk_length, sideways=st.floats(-0.3, 0.3))
def test_drift_across_the_walk_is_not_a_stride_error(theta, length, sideways):
    walk = _walk(theta, length)
    across = (-math.sin(theta) * sideways, math.cos(theta) * sideways)
    assert StrideScale().learned(walk, across).scale == pytest.approx(1.0, abs=1e-9)


@given(s=true_scale, theta=heading, length=walk_length)
def test_the_commanded_move_lands_on_the_wanted_one_once_learned(s, theta, length):
    stride = StrideScale(prior_m=1e-6)
    for _ in range(3):
        walk = _walk(0.2, 1.0)
        stride = stride.learned(walk, _drift(walk, s))
    wanted = _walk(theta, length)
    commanded = stride.command(wanted)
    truly = (s * commanded[0], s * commanded[1])
    assert truly == pytest.approx(wanted, abs=1e-6)


def test_one_slippery_walk_moves_the_estimate_little_and_it_stays_bounded():
    walk = (1.0, 0.0)
    once = StrideScale().learned(walk, (0.3, 0.0))  # a 30 % slip on one walk
    assert once.scale == pytest.approx(0.85)
    wild = StrideScale(prior_m=0.01).learned(walk, (5.0, 0.0))
    assert wild.scale == 0.5
    with pytest.raises(ValueError, match="prior_m must be > 0"):
        StrideScale(prior_m=0.0)
