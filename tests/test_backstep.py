"""The back-step re-look: a vine whose visit fails is looked at again, once, before it is skipped."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.events import Backstep, Sighted, Skipped
from vinum_bt.geometry.next_vine import back_step_pose
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.labels import mask_of
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D, RowLine


class _BlockedFor:
    """The simulator, except that the first ``count`` goals near one point fail (a blockage that clears)."""

    def __init__(self, robot, blocked: tuple[float, float], radius: float, count: int) -> None:
        self._robot = robot
        self.blocked = blocked
        self.radius = radius
        self.count = count
        self.refused = 0

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def navigate(self, goal: Pose2D):
        if self.refused < self.count and math.hypot(goal.x - self.blocked[0], goal.y - self.blocked[1]) < self.radius:
            self.refused += 1
            task = ManualTask()
            task.finish(TaskStatus.FAILED, code=1, message="path blocked")
            return task
        return self._robot.navigate(goal)


class _TrunkDropout:
    """The simulator, except that one vine's trunk vanishes from the frames (colour and depth)
    while the robot stands within ``before`` metres short of it along x."""

    def __init__(self, robot, vine_id: int, before: float) -> None:
        self._robot = robot
        self.vine_id = vine_id
        self.x = robot.layout.targets[vine_id].xy[0]
        self.before = before
        self.hidden = 0

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def frame(self):
        frame = self._robot.frame()
        if frame is None or frame.segmentation is None or not 0 <= self.x - self._robot.true_pose().x <= self.before:
            return frame
        mask = mask_of(frame.segmentation, "vine", self.vine_id)
        if not mask.any():
            return frame
        self.hidden += 1
        sky = mask_of(frame.segmentation, "background")
        fill = frame.rgb[sky].mean(axis=0) if sky.any() else np.zeros(3)
        rgb, depth = frame.rgb.copy(), frame.depth.copy()
        rgb[mask], depth[mask] = fill.astype(np.uint8), np.nan
        return dataclasses.replace(frame, rgb=rgb, depth=depth)


def _run(robot, params: dict):
    context = MissionContext(robot=robot)
    events = []
    context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
    root = build_tree(load_tree("vineyard_row", params=params), context)
    result = Runner(root, context, rate_hz=10.0, max_time=600.0).run()
    return result, events


def _blocked_third_vine(count: int) -> _BlockedFor:
    sim = make_sim_robot("default_row", "hyqreal", seed=0)
    trunk = sim.layout.targets[2].xy
    # the third vine's base goal (0.9 m to its right, minus the 0.55 m arm mount), as in
    # tests/test_mission_trees.py: the disc is small enough to spare the neighbours' goals
    return _BlockedFor(sim, (trunk[0] - 0.55, trunk[1] - 0.9), radius=0.3, count=count)


@pytest.mark.slow
def test_a_vine_whose_first_approach_fails_is_visited_after_the_back_step():
    robot = _blocked_third_vine(count=2)  # both attempts of the first visit fail, then it clears
    result, events = _run(robot, {"nav_attempts": 2, "backstep": 0.6})
    assert result.reason == "success"
    assert robot.refused == 2
    names = [e.name for e in events]
    assert names.count("backstep") == 1
    assert "skipped" not in names
    assert names.count("pruned") == 8
    score = robot.score()
    assert score.visited == 8 and not score.skipped and not score.visited_twice and score.false_vines == 0
    step = next(e for e in events if isinstance(e, Backstep))
    assert names.index("backstep") < max(i for i, n in enumerate(names) if n == "pruned")
    assert step.data["distance"] == pytest.approx(0.6)


@pytest.mark.slow
def test_with_backstep_zero_the_same_vine_is_skipped():
    robot = _blocked_third_vine(count=2)
    result, events = _run(robot, {"nav_attempts": 2, "backstep": 0.0})
    assert result.reason == "incomplete"  # a skipped vine: exit 4, not SUCCESS
    names = [e.name for e in events]
    assert "backstep" not in names
    skipped = [e for e in events if isinstance(e, Skipped)]
    assert len(skipped) == 1 and skipped[0].data["reason"] == "unreachable"
    assert names.count("pruned") == 7


@pytest.mark.slow
def test_the_back_step_is_tried_once_per_vine_then_the_vine_is_skipped():
    robot = _blocked_third_vine(count=100)  # blocked for good
    result, events = _run(robot, {"nav_attempts": 2, "backstep": 0.6})
    assert result.reason == "incomplete"  # a skipped vine: exit 4, not SUCCESS
    names = [e.name for e in events]
    assert names.count("backstep") == 1
    assert robot.refused >= 4  # both attempts of the first visit and of the second
    assert [e.data["reason"] for e in events if isinstance(e, Skipped)] == ["unreachable"]
    assert names.count("pruned") == 7


@pytest.mark.slow
def test_a_vine_lost_from_the_frames_on_its_approach_is_still_visited():
    # the closed loop sees no target, walks to the vine's track, and the row goes on
    robot = _TrunkDropout(make_sim_robot("default_row", "hyqreal", seed=0), vine_id=3, before=2.0)
    result, events = _run(robot, {})
    assert result.reason == "success"
    assert robot.hidden > 0
    assert any(isinstance(e, Sighted) and not e.data["seen"] for e in events), "the dropout hid the target from the sighting"
    score = robot.score()
    assert score.visited == 8 and not score.skipped and score.false_vines == 0


_coord = st.floats(-50, 50, allow_nan=False)


@given(_coord, _coord, st.floats(-math.pi, math.pi), _coord, _coord, st.floats(-math.pi, math.pi), st.floats(0.05, 3.0))
def test_the_back_step_pose_is_distance_up_the_row_at_the_same_offset(px, py, pyaw, lx, ly, angle, distance):
    row = RowLine(point=(lx, ly), direction=(math.cos(angle), math.sin(angle)))
    pose = Pose2D(px, py, pyaw)
    goal = back_step_pose(row, pose, distance)
    u = np.array(row.direction)
    moved = np.array([goal.x - pose.x, goal.y - pose.y])
    assert float(moved @ u) == pytest.approx(-distance, abs=1e-9)
    assert float(moved[0] * u[1] - moved[1] * u[0]) == pytest.approx(0.0, abs=1e-9)  # same offset from the line
    assert goal.yaw == pytest.approx(row.heading)


def test_a_back_step_of_zero_is_refused():
    row = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    with pytest.raises(ValueError, match="back-step distance"):
        back_step_pose(row, Pose2D(0, 0), 0.0)
