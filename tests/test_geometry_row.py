"""Row lines: the paper's determinant + A/B/C rule, the robust RANSAC fit, and updates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from behaviours.row import RowMethod, RowSideChoice
from vinum_bt.geometry.row_determinant import determinant_row
from vinum_bt.geometry.row_ransac import ransac_rows
from vinum_bt.geometry.rowfit import ROW_METHODS, ROW_SIDES, fit_row
from vinum_bt.types import Pose2D, VineTrack


def _tracks(points) -> list[VineTrack]:
    return [VineTrack(i + 1, float(x), float(y), 3, 0.0, True) for i, (x, y) in enumerate(points)]


def _row(n: int, heading: float, origin=(0.0, 0.0), spacing=0.8, lateral=0.0):
    u = np.array([math.cos(heading), math.sin(heading)])
    nrm = np.array([-u[1], u[0]])
    return [tuple(np.array(origin) + u * spacing * i + nrm * lateral) for i in range(n)]


def _angle_between(d1, d2) -> float:
    return math.acos(min(1.0, abs(float(np.dot(d1, d2)))))


def test_determinant_rule_picks_the_row_not_the_line_across_the_alley():
    # two rows 2.5 m apart, the robot just before the start of the near (left) one
    near = _row(6, 0.0, (0.0, 1.0))
    far = _row(6, 0.0, (0.0, -1.5))
    points = near + far
    line = determinant_row(np.array(points), list(range(1, 13)), (-0.5, 0.2), epsilon=0.05, min_points=3)
    assert line is not None
    assert set(line.inlier_ids) == set(range(1, 7))
    assert line.direction[0] == pytest.approx(1.0, abs=1e-9)  # from gp down the row
    assert line.point == pytest.approx((0.0, 1.0), abs=1e-9)
    assert line.side == "left"


def test_determinant_rule_needs_gp_to_be_the_first_pose():
    # the robot stands mid-row: the line through the closest trunk has trunks on both sides
    points = _row(5, 0.0, (0.0, 1.0))
    assert determinant_row(np.array(points), [1, 2, 3, 4, 5], (1.6, 0.0), epsilon=0.05, min_points=5) is None


def test_the_determinant_is_relative_to_the_first_point():
    # scaled by the defining vector: the same offset passes next to gp but fails far from it
    points = [(0.0, 0.0), (0.8, 0.0), (1.6, 0.05)]
    assert determinant_row(np.array(points), [1, 2, 3], (-1.0, 0.0), epsilon=0.05, min_points=3) is not None
    assert determinant_row(np.array(points), [1, 2, 3], (-1.0, 0.0), epsilon=0.03, min_points=3) is None


@given(
    heading=st.floats(-math.pi, math.pi),
    seed=st.integers(0, 100_000),
    offset=st.tuples(st.floats(-20, 20), st.floats(-20, 20)),
)
def test_ransac_recovers_a_known_row_with_30_percent_outliers(heading, seed, offset):
    rng = np.random.default_rng(seed)
    inliers = np.array(_row(14, heading, offset)) + rng.normal(0.0, 0.02, size=(14, 2))
    centre = np.array(offset) + 5.2 * np.array([math.cos(heading), math.sin(heading)])
    outliers = centre + rng.uniform(-6.0, 6.0, size=(6, 2))  # 6 / 20 = 30 %
    points = np.vstack([inliers, outliers])
    robot = Pose2D(offset[0], offset[1], heading)
    lines = ransac_rows(points, list(range(1, 21)), robot, threshold=0.1, iterations=200, min_points=3, seed=seed)
    best = lines[0]
    truth = np.array([math.cos(heading), math.sin(heading)])
    assert _angle_between(best.direction, truth) < math.radians(2.0)
    assert float(np.dot(best.direction, truth)) > 0  # oriented the way the robot faces
    rel = np.array(best.point) - np.array(offset)
    assert abs(rel[0] * truth[1] - rel[1] * truth[0]) < 0.05  # on the true line
    assert set(range(1, 15)) <= set(best.inlier_ids)


def test_ransac_finds_both_sides_and_the_centre_line():
    left = _row(8, 0.3, (0.0, 0.0), lateral=1.2)
    right = _row(8, 0.3, (0.0, 0.0), lateral=-1.2)
    fit = fit_row(_tracks(left + right), Pose2D(-0.5, 0.0, 0.3), method="ransac", ransac_threshold=0.1)
    assert fit is not None and len(fit.lines) == 2
    assert {line.side for line in fit.lines} == {"left", "right"}
    assert fit.centre is not None
    assert fit.heading == pytest.approx(0.3, abs=1e-6)
    rel = np.array(fit.centre.point)
    assert abs(-math.sin(0.3) * rel[0] + math.cos(0.3) * rel[1]) < 1e-6  # midway: on the robot's line


def test_update_refines_the_row_with_new_vines_and_keeps_the_direction():
    first = fit_row(_tracks(_row(3, 0.0, (0.0, 1.0))), Pose2D(-0.5, 0.0, 0.0), method="determinant", epsilon=0.05)
    assert first is not None
    # the row curves a little further on; another row 2.5 m away must not capture it
    more = _row(3, 0.0, (0.0, 1.0)) + [(2.4, 1.05), (3.2, 1.1), (4.0, 1.15)] + _row(6, 0.0, (0.0, -1.5))
    updated = fit_row(_tracks(more), Pose2D(1.0, 0.3, math.pi), method="determinant", previous=first.working, band=0.4)
    assert updated is not None
    assert set(updated.working.inlier_ids) == {1, 2, 3, 4, 5, 6}
    assert updated.working.direction[0] > 0.99  # the robot faces back, the row still runs +x
    assert updated.working.direction[1] > 0  # follows the curve


def test_unknown_method_and_too_few_vines():
    tracks = _tracks(_row(2, 0.0))
    assert fit_row(tracks, Pose2D(0, 0), method="ransac") is None
    assert fit_row(tracks, Pose2D(0, 0), method="determinant") is None
    with pytest.raises(ValueError, match="method"):
        fit_row(tracks, Pose2D(0, 0), method="hough")


def test_every_method_and_side_a_tree_may_name_is_one_the_fit_takes() -> None:
    assert [m.value for m in RowMethod] == list(ROW_METHODS)
    assert [s.value for s in RowSideChoice] == [*ROW_SIDES, "arm"]  # arm: resolved to the profile's side by FitRow
