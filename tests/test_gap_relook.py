"""The gap re-look: before a row is declared complete, a gap where a vine should stand is
looked at again with relaxed thresholds; a vine found there is visited, one still not
found is suspected missing and the run ends incomplete (exit 4).

Whole missions on short generated rows, and the view pose's geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from sim_truth import MissionEvents

from vinum_bt.events import GapRelook, SuspectedMissing
from vinum_bt.geometry.row_gaps import gap_view_pose, past_the_end, suspected_missing, trunk_at
from vinum_bt.geometry.viewing import half_fov
from vinum_bt.robot.profile import load_profile
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.variants import write_variant
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import INCOMPLETE_EXIT, Runner
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import RowLine

# vine 3 of 6: a one-off thin trunk of very dark bark (HSV V ~26 as rendered), outside the
# window bark_robust learns from the row's brown trunks: never detected on the walk down the row
ODD_VINE = {"rows": {"vines": 6}, "trunk": {"odd_vines": [3], "odd_colour": [30, 22, 15], "odd_diameter": 0.03}}


def _mission(scenario, params: dict | None = None, truth: tuple[float, float] | None = None):
    robot = make_sim_robot(scenario, "hyqreal", seed=0)
    context = MissionContext(robot=robot)
    events = MissionEvents(robot, truth)
    context.events.subscribe(events)
    result = Runner(build_tree(load_tree("vineyard_row", params=params or {}), context), context, rate_hz=10.0, max_time=400.0).run()
    robot.close()
    return result, robot.score(), events


def test_the_view_pose_sees_the_expected_vine_from_the_robots_side_of_the_row():
    hyq = load_profile("hyqreal")
    cam = hyq.camera
    fov = half_fov(cam.cx, cam.width, cam.fx, 0.2)
    row = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    pose = gap_view_pose((2.4, 0.0), row, (4.0, -0.9), 0.9, hyq.arm_mount, hyq.arm_side, (cam.mount_xyz[0], cam.mount_xyz[1]), cam.mount_rpy[2], fov, 0.8)
    assert pose is not None and pose.yaw == pytest.approx(0.0) and pose.y == pytest.approx(-0.9)
    cx, cy = pose.x + cam.mount_xyz[0], pose.y + cam.mount_xyz[1]
    bearing = math.atan2(0.0 - cy, 2.4 - cx) - cam.mount_rpy[2]
    assert abs(bearing) <= fov + 1e-9 and math.hypot(2.4 - cx, cy) >= 0.8
    assert pose.x < 2.4 - hyq.arm_mount[0]  # short of where the arm would stand beside it


@pytest.mark.slow
def test_a_vine_hard_to_see_from_the_path_is_found_by_the_relook_and_visited(tmp_path):
    row = write_variant(tmp_path / "odd.yaml", "default_row", ODD_VINE)
    without, score, _ = _mission(row, {"gap_relook": False})
    assert score.visited == 5 and without.exit_code == INCOMPLETE_EXIT  # what the walk down the row alone finds
    result, score, events = _mission(row, truth=(2.4, 0.0))
    (look,) = [e for e in events if isinstance(e, GapRelook) and not e.row_end]
    expected = events.truth_at(look)  # vine 3, in the map frame the mission works in then
    assert math.hypot(look.expected[0] - expected[0], look.expected[1] - expected[1]) < 0.25, (look.expected, expected)
    assert score.visited == 6 and not score.false_vines and not score.visited_twice, score.table()
    assert result.reason == "success" and result.exit_code == 0
    assert not [e for e in events if isinstance(e, SuspectedMissing)]


@pytest.mark.slow
def test_a_truly_missing_vine_is_still_suspected_missing_after_the_relook(tmp_path):
    row = write_variant(tmp_path / "gap.yaml", "default_row", {"rows": {"vines": 6, "missing": [3]}})
    result, score, events = _mission(row, truth=(2.4, 0.0))  # vine 3 of a 0.8 m row
    assert [e for e in events if isinstance(e, GapRelook)], "the gap was looked at again"
    (missing,) = [e for e in events if isinstance(e, SuspectedMissing)]
    expected = events.truth_at(missing)  # in the map frame the mission works in then
    assert math.hypot(missing.x - expected[0], missing.y - expected[1]) < 0.15
    assert result.exit_code == INCOMPLETE_EXIT and score.visited == 5 and not score.false_vines
    (headline,) = result.incomplete
    assert headline.startswith("ROW INCOMPLETE: 1 vine(s) suspected missing (-1 at (2.")


def test_a_row_that_lost_every_other_vine_has_its_gaps_found_without_a_spacing_prior():
    """Vines 0, 1, 3, 5 of a 0.8 m row: the median gap is 1.6 m, but the spacing is 0.8 m (bark_grey, seed 1, exited 0 with 4/6)."""
    row = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    found = [(0.0, 0.0), (0.8, 0.02), (2.4, -0.01), (4.0, 0.0)]
    assert [round(x, 1) for x, _ in suspected_missing(found, row)] == [1.6, 3.2]
    # one trunk seen twice, 0.45 m from its neighbour, among regular gaps does not halve the spacing
    assert suspected_missing([(0.0, 0.0), (0.8, 0.0), (1.25, 0.0), (2.05, 0.0), (2.85, 0.0)], row) == []


@given(heading=st.floats(-math.pi, math.pi), spacing=st.floats(0.5, 1.2), offset=st.floats(-0.1, 0.1), count=st.integers(0, 3))
def test_past_the_end_is_a_spacing_on_from_the_last_vine_beside_the_row(heading, spacing, offset, count):
    c, s = math.cos(heading), math.sin(heading)
    row = RowLine(point=(0.0, 0.0), direction=(c, s))
    found = [(k * spacing * c - offset * s, k * spacing * s + offset * c) for k in (2, 0, 1)]  # any order
    ahead = past_the_end(found, row, spacing=spacing, count=count)
    assert len(ahead) == count
    for j, (x, y) in enumerate(ahead, start=1):
        assert x * c + y * s == pytest.approx((2 + j) * spacing, abs=1e-9)  # along the row, past vine 2
        assert -x * s + y * c == pytest.approx(offset, abs=1e-9)  # as far beside the line as the last vine
    np.testing.assert_allclose(past_the_end(found, row), past_the_end(found, row, spacing=spacing), atol=1e-9)  # the spacing estimated when not given
    assert past_the_end([], row, spacing=spacing) == []


def test_a_trunk_at_the_expected_position_is_a_tight_cluster_and_fog_is_not():
    rng = np.random.default_rng(0)
    expected = (2.4, 0.0)
    trunk = [(2.42 + dx, 0.01 + dy) for dx, dy in rng.normal(0.0, 0.01, (5, 2))]
    far = [(3.4, 0.0), (2.4, 0.9)]  # another vine, a stake beside the row: not looked at
    assert sorted(trunk_at(far + trunk, expected, 0.3, 0.04, 3)) == [2, 3, 4, 5, 6]
    fog = [(2.4 + dx, dy) for dx, dy in rng.uniform(-0.2, 0.2, (5, 2))]  # relaxed thresholds' pick from fog wanders by decimetres
    assert trunk_at(fog, expected, 0.3, 0.04, 3) == []
    assert trunk_at(trunk[:2], expected, 0.3, 0.04, 3) == []  # too few frames saw it
    assert trunk_at([], expected, 0.3, 0.04, 1) == []
