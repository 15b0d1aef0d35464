"""Row lines: the paper's determinant + A/B/C rule, the robust RANSAC fit, and updates."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from behaviours.row import RowMethod, RowSideChoice
from vinum_bt.geometry.row_determinant import determinant_row
from vinum_bt.geometry.row_gaps import crowded
from vinum_bt.geometry.row_ransac import ransac_rows, regularity
from vinum_bt.geometry.rowfit import ROW_METHODS, ROW_SIDES, fit_row
from vinum_bt.types import Pose2D, RowLine, VineTrack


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


@given(
    stakes=st.integers(2, 4),
    beside=st.floats(0.45, 1.0),
    tilt=st.floats(-0.12, 0.12),
    start=st.floats(0.2, 1.2),
    gap=st.floats(0.4, 0.9),
    seed=st.integers(0, 1000),
)
def test_a_line_of_stakes_too_near_the_row_for_an_alley_is_not_worked_as_the_row(stakes, beside, tilt, start, gap, seed):
    # clutter_dense seeds 10 and 13: three stakes lined up a metre beside a row of four
    # trunks, between the row and the robot; RANSAC took them for the row's other side and
    # the nearest line, the stakes, was worked (seed 13: 0 of 6 vines, exit 0). No robot can
    # stand between two lines this close to work either, so one of them is clutter
    row = _row(stakes + 1, 0.0, (0.0, 0.0))
    u = np.array([math.cos(tilt), math.sin(tilt)])
    line = [tuple(np.array([start, -beside]) + u * gap * k * (1 + 0.5 * (k % 2))) for k in range(stakes)]
    assume(min(abs(y) for _, y in line) >= 0.4 and max(abs(y) for _, y in line) <= 1.15)  # off the row, short of the robot's side
    tracks = _tracks(row + line)
    robot = Pose2D(-1.5, -1.2, 0.0)
    fit = fit_row(tracks, robot, method="ransac", ransac_threshold=0.1, seed=seed, min_alley=1.2)
    assert fit is not None
    assert set(fit.working.inlier_ids) == set(range(1, stakes + 2)) and len(fit.lines) == 1  # the row, and no other side


def test_two_lines_with_no_alley_between_them_and_as_many_trunks_the_one_along_the_prior_heading_is_the_row():
    # clutter_dense seed 14: three trunks of the row (one hidden) and three stakes nearer the
    # robot, 0.19 rad off the row: on a tie the heading the mission was given decides
    from vinum_bt.geometry.rowfit import RowPrior

    row = [(0.0, 0.0), (0.8, 0.0), (4.0, 0.0)]
    stakes = [(0.37, -0.46), (0.91, -0.49), (1.91, -0.75)]
    tracks = _tracks(row + stakes)
    robot = Pose2D(-1.5, -1.0, 0.0)
    fit = fit_row(tracks, robot, method="ransac", prior=RowPrior(0.0), min_alley=1.2)
    assert fit is not None and set(fit.working.inlier_ids) == {1, 2, 3}
    nearest = fit_row(tracks, robot, method="ransac", prior=RowPrior(0.0))
    assert nearest is not None and set(nearest.working.inlier_ids) == {4, 5, 6}  # without the alley rule: the nearer line, the stakes


def test_two_rows_an_alley_apart_stay_the_two_sides_and_the_nearer_is_worked():
    near = _row(5, 0.0, (0.0, 0.0))
    far = _row(5, 0.0, (0.0, -2.2))
    fit = fit_row(_tracks(near + far), Pose2D(-1.5, -0.8, 0.0), method="ransac", ransac_threshold=0.1, min_alley=1.2)
    assert fit is not None and len(fit.lines) == 2 and fit.centre is not None
    assert set(fit.working.inlier_ids) == set(range(1, 6))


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


def _arc(n: int, spacing: float, curvature: float) -> list[tuple[float, float]]:
    """Trunks ``spacing`` apart along an arc from the origin heading +x, bending left."""
    return [(math.sin(curvature * k * spacing) / curvature, (1 - math.cos(curvature * k * spacing)) / curvature) for k in range(n)]


def test_a_windowed_update_follows_a_curved_row_by_its_local_tangent_not_its_chord():
    # curved_row: 10 trunks 0.8 m apart bending at 0.08 rad/m; the robot works vine 8 (s = 5.6 m, tangent 0.45 rad)
    trunks = _arc(10, 0.8, 0.08)
    first = fit_row(_tracks(trunks[:4]), Pose2D(-1.0, -1.0, 0.0), method="ransac")
    assert first is not None
    robot = Pose2D(trunks[7][0], trunks[7][1] - 0.9, 0.45)
    chord = local = first
    for _ in range(3):  # the mission updates the line at every vine; each window update turns it further
        chord = fit_row(_tracks(trunks), robot, method="ransac", previous=chord.working, band=0.4)
        local = fit_row(_tracks(trunks), robot, method="ransac", previous=local.working, band=0.4, window=2.5)
        assert chord is not None and local is not None
    tangent = 0.08 * 5.6
    local_heading, chord_heading = (math.atan2(f.working.direction[1], f.working.direction[0]) for f in (local, chord))
    assert abs(local_heading - tangent) < 0.06, f"windowed line at {local_heading:.2f} rad, tangent {tangent:.2f}"
    assert abs(chord_heading - tangent) > 0.15  # the whole-row line lags behind the curve
    assert set(local.working.inlier_ids) <= {5, 6, 7, 8, 9, 10}


@given(heading=st.floats(-math.pi, math.pi), window=st.floats(0.5, 20.0), at=st.floats(-2.0, 10.0))
def test_on_a_straight_row_the_window_changes_nothing_but_the_vines_it_holds(heading, window, at):
    c, s = math.cos(heading), math.sin(heading)
    trunks = [(k * 0.8 * c, k * 0.8 * s) for k in range(12)]
    first = fit_row(_tracks(trunks[:3]), Pose2D(-0.9 * s - c, 0.9 * c - s, heading), method="ransac")
    assert first is not None
    robot = Pose2D(at * c - 0.9 * s, at * s + 0.9 * c, heading)
    whole = fit_row(_tracks(trunks), robot, method="ransac", previous=first.working, band=0.4)
    local = fit_row(_tracks(trunks), robot, method="ransac", previous=first.working, band=0.4, window=window)
    assert whole is not None and local is not None
    assert abs(local.working.direction[0] * whole.working.direction[0] + local.working.direction[1] * whole.working.direction[1]) > 1 - 1e-9
    assert len(local.working.inlier_ids) >= 3 and set(local.working.inlier_ids) <= set(whole.working.inlier_ids)
    assert local.working.side == whole.working.side


def test_the_points_that_continue_a_bending_row_past_its_last_vine():
    from vinum_bt.geometry.row_gaps import continuing_the_row
    from vinum_bt.types import RowLine

    trunks = _arc(10, 0.8, 0.08)
    chord = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    stake = (trunks[8][0], trunks[8][1] - 0.9)  # beside the row, not on its curve
    far = (trunks[9][0] + 4.0, trunks[9][1] + 1.2)  # on past a gap of five spacings: another row's
    points = [trunks[8], trunks[9], stake, far]
    assert continuing_the_row(trunks[:8], points, chord, 0.4, 2.0) == [0, 1]
    assert continuing_the_row(trunks[:2], points, chord, 0.4, 2.0) == []  # too few vines to know the curve


@given(heading=st.floats(-math.pi, math.pi), offset=st.floats(0.6, 3.0))
def test_nothing_beside_a_straight_row_or_behind_its_end_continues_it(heading, offset):
    from vinum_bt.geometry.row_gaps import continuing_the_row
    from vinum_bt.types import RowLine

    c, s = math.cos(heading), math.sin(heading)
    trunks = [(k * 0.8 * c, k * 0.8 * s) for k in range(6)]
    row = RowLine(point=(0.0, 0.0), direction=(c, s))
    beside = [(x - offset * s, y + offset * c) for x, y in trunks] + [(x + offset * s, y - offset * c) for x, y in trunks]
    behind = [(-0.8 * c, -0.8 * s)]
    assert continuing_the_row(trunks, beside + behind, row, 0.4, 2.0) == []
    assert continuing_the_row(trunks, [(4.8 * c, 4.8 * s)], row, 0.4, 2.0) == [0]


@given(heading=st.floats(-math.pi, math.pi), stakes=st.floats(0.31, 0.38), shift=st.floats(-0.1, 0.1))
def test_an_update_between_the_row_and_a_stake_line_beside_it_keeps_the_row(heading, stakes, shift):
    """As many stakes as trunks stand a parallel line beside the row, both inside the band
    of a previous line the drift has moved a little off the row: the refit through both
    lies between them and keeps neither (the lines stand more than twice the trim, 0.15 m,
    apart), so the line nearest the previous one is the row (clutter_beside seeds 2 and 3
    approached a stake as a vine)."""
    c, s = math.cos(heading), math.sin(heading)
    trunks = [(k * 0.8 * c, k * 0.8 * s) for k in range(4)]
    beside = [(x - stakes * s, y + stakes * c) for x, y in trunks]
    previous = fit_row(_tracks(trunks[:3]), Pose2D(-0.9 * s - c, 0.9 * c - s, heading), method="ransac")
    assert previous is not None
    moved = replace(previous.working, point=(previous.working.point[0] - shift * s, previous.working.point[1] + shift * c))
    updated = fit_row(_tracks(trunks + beside), Pose2D(1.2 * c + 0.9 * s, 1.2 * s - 0.9 * c, heading), method="ransac", previous=moved, band=0.4)
    assert updated is not None
    assert set(updated.working.inlier_ids) == {1, 2, 3, 4}
    px, py = updated.working.point
    assert abs(-s * px + c * py) < 1e-6  # on the row, not between it and the stakes


@given(
    spacing=st.floats(0.5, 1.5),
    slots=st.lists(st.booleans(), min_size=2, max_size=10),
    jitter=st.lists(st.floats(-0.03, 0.03), min_size=12, max_size=12),
)
def test_a_row_with_missing_vines_and_jitter_is_regular(spacing, slots, jitter):
    # vines a spacing apart, two neighbours seen, up to two missing in a row (a gap of 2-3 spacings), +-3 % along the row
    present = [True, True, *slots]
    assume("FFF" not in "".join("T" if here else "F" for here in present))
    positions = [k * spacing + jitter[k] * spacing for k, here in enumerate(present) if here]
    assert regularity(np.array(positions)) == 1.0


def test_two_vines_and_a_line_of_stakes_do_not_outweigh_the_row():
    # false_positives seed 9's initial search: vines 1-3 on the row (y = 0), stakes 0.5-1.1 m off it that
    # line up with vines 1 and 2 at -0.21 rad; by count alone that line (5 trunks) beat the row (3)
    vines = [(0.01, 0.0), (0.79, -0.011), (1.589, -0.006)]
    stakes = [(1.996, -0.50), (4.097, -0.724), (5.094, -1.07)]
    pts = np.array(vines + stakes)
    assert regularity(np.array([0.0, 0.78, 2.04, 4.19, 5.23])) == 0.5  # gaps of 1, 1.62, 2.76, 1.33 of the smallest
    lines = ransac_rows(pts, [1, 2, 3, 4, 5, 6], Pose2D(-1.2, -0.9, 0.0), 0.15, 200, 3, seed=0)
    assert sorted(lines[0].inlier_ids) == [1, 2, 3]
    assert abs(lines[0].heading) < 0.02


@given(
    heading=st.floats(-math.pi, math.pi),
    spacing=st.floats(0.5, 1.5),
    n=st.integers(5, 10),
    jitter=st.lists(st.floats(-0.1, 0.1), min_size=10, max_size=10),
    lateral=st.lists(st.floats(-0.06, 0.06), min_size=10, max_size=10),
    slot=st.integers(0, 9),
    at=st.floats(-0.25, 0.25),
    beside=st.floats(-1.2, 1.2),
)
def test_a_stake_handled_level_with_a_vine_is_named_and_a_regular_row_is_not(heading, spacing, n, jitter, lateral, slot, at, beside):
    # vines a spacing apart (+-10 % along the row, +-6 cm across it): no two nearer than a third of the spacing
    u = np.array([math.cos(heading), math.sin(heading)])
    nrm = np.array([-u[1], u[0]])
    vines = [tuple(u * spacing * (k + jitter[k]) + nrm * lateral[k]) for k in range(n)]
    row = RowLine((0.0, 0.0), (float(u[0]), float(u[1])))
    assert crowded(vines, row) == []
    assert crowded(vines, row, spacing=spacing) == []
    # a stake handled as a vine a quarter spacing or less along the row from vine k, anywhere across it
    k = slot % n
    stake = tuple(np.array(vines[k]) + u * spacing * at + nrm * beside)
    for prior in (0.0, spacing):
        assert [set(pair) for pair in crowded([*vines, stake], row, spacing=prior)] == [{k, n}]


def test_crowded_needs_a_spacing_or_three_vines():
    row = RowLine((0.0, 0.0), (1.0, 0.0))
    assert crowded([(0.0, 0.0), (0.1, 0.0)], row) == []  # two vines: no spacing to judge by
    assert crowded([(0.0, 0.0), (0.1, 0.0)], row, spacing=0.8) == [(0, 1)]
    assert crowded([(0.0, 0.0), (0.8, 0.0), (0.9, 0.3)], row) == [(1, 2)]
    assert crowded([(0.0, 0.0), (0.8, 0.0), (0.9, 0.3)], row, fraction=0.0) == []


def test_a_tight_row_of_three_beats_four_trunks_strung_loosely_along_the_threshold():
    # clutter_dense seed 93's initial search: vines 1, 3, 4 on the row (y = 0), stakes 0.5-1.2 m off it;
    # the line through stakes 5 and 7 also passes vines 1 and 3, 12 and 15 cm off (the threshold is 15):
    # four inliers, regularly spaced, beat the row's three, and the row was worked at -0.28 rad (5/6, exit 0).
    # Inliers weigh less the farther they stand off the line, so the row's three, within 5 cm, win.
    tracks = _tracks([(-0.007, -0.012), (0.298, -0.691), (0.800, 0.022), (1.601, 0.005), (2.186, -0.552), (2.675, -1.164), (2.896, -0.768)])
    pts = np.array([[t.x, t.y] for t in tracks])
    lines = ransac_rows(pts, [t.id for t in tracks], Pose2D(-0.6, -0.9, 0.0), 0.15, 200, 3, seed=0)
    assert sorted(lines[0].inlier_ids) == [1, 3, 4]
    assert abs(lines[0].heading) < 0.03
