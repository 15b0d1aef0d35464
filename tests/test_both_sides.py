"""Both sides of a row: the line on the arm's side, the turn, and the whole loop in the simulator."""

from __future__ import annotations

import math

import py_trees
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.events import Pruned
from vinum_bt.geometry.next_vine import turn_around_pose
from vinum_bt.geometry.rowfit import fit_row
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D, VineTrack, wrap_angle


def _alley() -> list[VineTrack]:
    # two lines of 6 trunks, 2.2 m apart (y = 0 and y = 2.2), the robot between them
    points = [(0.8 * i, 0.0) for i in range(6)] + [(0.8 * i, 2.2) for i in range(6)]
    return [VineTrack(k + 1, x, y, 3, 0.0, True) for k, (x, y) in enumerate(points)]


@pytest.mark.parametrize(("yaw", "side", "line_y"), [(0.0, "left", 2.2), (0.0, "right", 0.0), (math.pi, "left", 0.0), (math.pi, "right", 2.2)])
def test_the_initial_fit_takes_the_line_on_the_side_asked_for(yaw, side, line_y):
    # nearer to y = 0, so "nearest" would always take that line
    fit = fit_row(_alley(), Pose2D(2.0, 0.9, yaw), method="ransac", side=side)
    assert fit is not None and len(fit.lines) == 2
    assert fit.working.side == side
    assert fit.working.point[1] == pytest.approx(line_y, abs=1e-6)
    assert math.cos(fit.working.heading - yaw) > 0.99, "the line points the way the robot faces"
    assert fit_row(_alley(), Pose2D(2.0, 0.9, yaw), method="ransac").working.point[1] == pytest.approx(0.0, abs=1e-6)


def test_no_line_on_the_side_asked_for_is_no_fit():
    one_line = [VineTrack(k + 1, 0.8 * k, 0.0, 3, 0.0, True) for k in range(5)]
    assert fit_row(one_line, Pose2D(1.0, 1.0, 0.0), method="ransac", side="left") is None
    assert fit_row(one_line, Pose2D(1.0, 1.0, 0.0), method="determinant", side="left") is None
    assert fit_row(one_line, Pose2D(1.0, 1.0, 0.0), method="ransac", side="right") is not None
    with pytest.raises(ValueError, match="row side"):
        fit_row(one_line, Pose2D(1.0, 1.0, 0.0), side="up")


coord = st.floats(-50.0, 50.0, allow_nan=False)


@given(coord, coord, st.floats(-math.pi, math.pi), st.floats(0.0, 3.0))
def test_turning_around_reverses_the_heading_after_stepping_ahead(x, y, yaw, advance):
    goal = turn_around_pose(Pose2D(x, y, yaw), advance)
    assert abs(wrap_angle(goal.yaw - yaw)) == pytest.approx(math.pi, abs=1e-9)
    assert math.hypot(goal.x - x, goal.y - y) == pytest.approx(advance, abs=1e-9)
    assert (goal.x - x) * math.cos(yaw) + (goal.y - y) * math.sin(yaw) == pytest.approx(advance, abs=1e-9)


@pytest.mark.slow
def test_the_both_sides_tree_visits_every_vine_of_both_lines_once():
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot("two_rows", "hyqreal", seed=0)
    try:
        context = MissionContext(robot=robot)
        events = []
        context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
        root = build_tree(load_tree("vineyard_row_both_sides"), context)
        result = Runner(root, context, rate_hz=10.0, max_time=600.0).run()
        score = robot.score()
        rows = {t.id: t.row for t in robot.layout.targets}
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    assert result.reason == "success"
    assert {r for r in rows.values()} == {0, 1} and score.total_vines == 16
    assert score.visited == 16 and not score.skipped and not score.visited_twice
    assert score.false_vines == 0, "every arrival has its vine on the arm's side, 0.9 m away"
    assert score.stats()["max_m"] < 0.15
    # the loop: the whole arm-side line first (row 1, on the left walking +x), then the other
    order = [rows[a.vine_id] for a in score.arrivals]
    assert order == [1] * 8 + [0] * 8
    assert [e.name for e in events].count("row_complete") == 2
    pruned = [e.data["vine_id"] for e in events if isinstance(e, Pruned)]
    assert len(pruned) == 16 and len(set(pruned)) == 16, "the second side numbers its vines after the first's (one ledger)"
    assert all(math.cos(a.true_pose.yaw) > 0.9 for a in score.arrivals[:8])
    assert all(math.cos(a.true_pose.yaw) < -0.9 for a in score.arrivals[8:])


def test_one_row_side_type_for_lines_the_arm_and_their_json() -> None:
    from vinum_bt.events import jsonable
    from vinum_bt.robot.profile import load_profile
    from vinum_bt.types import RowSide

    fit = fit_row(_alley(), Pose2D(2.0, 0.9, 0.0), method="ransac")
    assert fit is not None and fit.centre is not None
    assert {type(line.side) for line in [*fit.lines, fit.centre]} == {RowSide}
    assert {line.side for line in fit.lines} == {RowSide.LEFT, RowSide.RIGHT} and fit.centre.side is RowSide.CENTRE
    assert type(load_profile("hyqreal").arm_side) is RowSide
    assert jsonable(fit.centre)["side"] == "centre" and type(jsonable(fit.centre)["side"]) is str
