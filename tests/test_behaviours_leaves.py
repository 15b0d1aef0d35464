"""Leaves on their own: NavigateTo times out on the mission clock and cancels; MarkVine rejects bad input."""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from behaviours.mark import MarkVine
from behaviours.navigate import NavigateTo
from vinum_bt.errors import VinumError
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D, VineTrack


class _Clock:
    t = 0.0

    def now(self) -> float:
        return self.t


class _Robot:
    """A scripted robot whose goals never finish on their own."""

    def __init__(self) -> None:
        self.clock = _Clock()
        self.profile = RobotProfile("test", 0.9, (0.5, 0.0))
        self.tasks: list[ManualTask] = []

    def base_pose(self) -> Pose2D:
        return Pose2D(0.0, 0.0)

    def navigate(self, goal: Pose2D) -> ManualTask:
        task = ManualTask()
        task.set_active()
        self.tasks.append(task)
        return task


@pytest.fixture
def context():
    return MissionContext(robot=_Robot())


def _seed(key: str, value) -> None:
    py_trees.blackboard.Blackboard.set(key, value)


def test_navigate_times_out_on_the_mission_clock_and_cancels_the_goal(context):
    _seed("/goal", Pose2D(1.0, 0.0))
    leaf = NavigateTo("Go", context)
    leaf.setup_ports(port_remappings={"goal": "/goal", "timeout": "/timeout"})
    _seed("/timeout", 5.0)
    leaf.tick_once()
    assert leaf.status == Status.RUNNING
    context.adapter.clock.t = 4.0
    leaf.tick_once()
    assert leaf.status == Status.RUNNING
    context.adapter.clock.t = 5.5
    leaf.tick_once()
    assert leaf.status == Status.FAILURE
    assert context.robot.tasks[0].status() is TaskStatus.CANCELLED


def test_stopping_navigate_cancels_its_goal(context):
    _seed("/goal", Pose2D(1.0, 0.0))
    leaf = NavigateTo("Go", context)
    leaf.setup_ports(port_remappings={"goal": "/goal"})
    leaf.tick_once()
    leaf.stop(Status.INVALID)
    assert context.robot.tasks[0].status() is TaskStatus.CANCELLED


def test_mark_vine_records_a_skip_and_rejects_an_unknown_status(context):
    book = VineBook()
    _seed("/vine", VineTrack(4, 1.0, 2.0, 3, 0.0, True))
    _seed("/book", book)
    _seed("/status", "skipped")
    leaf = MarkVine("Skip", context)
    leaf.setup_ports(port_remappings={"vine": "/vine", "book": "/book", "status": "/status"})
    leaf.tick_once()
    assert leaf.status == Status.SUCCESS and book.handled_ids() == {4}
    _seed("/status", "done")
    with pytest.raises(VinumError, match="cannot mark a vine 'done'"):
        leaf.tick_once()
