"""Multi-view confirmation in the mission: the initial search's step gives every vine a second viewpoint."""

from __future__ import annotations

import pytest

from vinum_bt.events import Fault, RowFitted, SearchStep, VineConfirmed
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree

pytestmark = pytest.mark.slow  # whole missions


def _run(params: dict):
    robot = make_sim_robot("default_row", "hyqreal", seed=0)
    context = MissionContext(robot=robot)
    events = []
    context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
    root = build_tree(load_tree("vineyard_row", params=params), context)
    result = Runner(root, context, rate_hz=10.0, max_time=600.0).run()
    return robot, result, events


def test_with_a_step_back_two_viewpoints_confirm_the_row_and_every_vine_is_visited():
    robot, result, events = _run({"search_step": -0.4, "min_views": 2})
    assert result.reason == "success"
    fitted = next(i for i, e in enumerate(events) if isinstance(e, RowFitted))
    steps = [i for i, e in enumerate(events) if isinstance(e, SearchStep)]
    assert len(steps) == 1 and steps[0] < fitted, "the search stepped once, before the row was fitted"
    assert events[steps[0]].data["distance"] == pytest.approx(-0.4)
    score = robot.score()
    assert score.visited == score.total_vines == 8
    assert not score.skipped and score.false_vines == 0 and not score.visited_twice


def test_standing_still_two_viewpoints_never_come_and_the_search_fails():
    robot, result, events = _run({"search_step": 0.0, "min_views": 2, "search_timeout": 5.0})
    assert result.reason != "success"
    faults = [e for e in events if isinstance(e, Fault)]
    assert faults and faults[0].data["stage"] == "initial_search"
    assert not [e for e in events if isinstance(e, VineConfirmed)]
