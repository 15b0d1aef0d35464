"""Reliable depth (Algorithm 2): the fast integral-image version equals the paper's loop."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.perception.depth import ReliableDepth, reliable_depth_reference


@st.composite
def depth_with_holes(draw):
    h = draw(st.integers(1, 40))
    w = draw(st.integers(1, 40))
    seed = draw(st.integers(0, 2**32 - 1))
    hole_fraction = draw(st.sampled_from([0.0, 0.3, 0.9, 0.99, 1.0]))
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.3, 8.0, size=(h, w)).astype(np.float32)
    depth[rng.random((h, w)) < hole_fraction] = np.nan
    v = draw(st.integers(0, h - 1))
    u = draw(st.integers(0, w - 1))
    return depth, u, v


@given(depth_with_holes(), st.integers(1, 4))
def test_fast_equals_paper_loop(case, n_pixels):
    depth, u, v = case
    expected = reliable_depth_reference(depth, u, v, n_pixels)
    got = ReliableDepth(depth, n_pixels)(u, v)
    if math.isnan(expected):
        assert math.isnan(got)
    else:
        assert got == pytest.approx(expected, rel=1e-5)


def test_all_nan_image_gives_nan():
    depth = np.full((48, 64), np.nan, dtype=np.float32)
    assert math.isnan(ReliableDepth(depth)(10, 20))
    assert math.isnan(reliable_depth_reference(depth, 10, 20))


def test_no_nan_is_the_mean_of_the_first_5x5_window():
    depth = np.arange(100, dtype=np.float32).reshape(10, 10)
    assert ReliableDepth(depth)(5, 5) == pytest.approx(float(depth[3:8, 3:8].mean()))


def test_border_point_uses_the_clipped_window():
    depth = np.arange(100, dtype=np.float32).reshape(10, 10)
    assert ReliableDepth(depth)(0, 9) == pytest.approx(float(depth[7:10, 0:3].mean()))
    assert ReliableDepth(depth)(9, 0) == reliable_depth_reference(depth, 9, 0)


def test_hole_around_the_point_reaches_the_nearest_valid_ring():
    depth = np.full((41, 41), np.nan, dtype=np.float32)
    depth[20, 32] = 3.0  # 12 px right of the centre: found at step 6 (half-width 12)
    depth[0, 0] = 9.0  # only inside the whole-image window: never averaged in
    assert ReliableDepth(depth)(20, 20) == pytest.approx(3.0)
    assert reliable_depth_reference(depth, 20, 20) == pytest.approx(3.0)


def test_point_outside_the_image_is_refused():
    with pytest.raises(ValueError, match="outside"):
        ReliableDepth(np.ones((4, 4), np.float32))(4, 0)
