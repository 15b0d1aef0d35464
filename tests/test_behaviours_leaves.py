"""Leaves on their own: NavigateTo times out on the mission clock and cancels; MarkVine rejects bad input; the window narrows, and bounds the gap look."""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from behaviours.filtering import FilterDetections
from behaviours.gap_relook import SelectGapVine
from behaviours.mark import MarkVine
from behaviours.navigate import NavigateTo
from behaviours.row_state import StartRow
from vinum_bt.errors import VinumError
from vinum_bt.events import ClusterNarrowed
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D, RowLine, TrunkDetection, VineTrack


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


def _narrowings(context) -> list[ClusterNarrowed]:
    seen: list[ClusterNarrowed] = []
    context.events.subscribe(lambda e: seen.append(e) if isinstance(e, ClusterNarrowed) else None)
    return seen


def test_start_row_narrows_the_window_to_a_fraction_of_a_known_spacing(context):
    seen = _narrowings(context)
    for key, value in {"/radius": 0.3, "/spacing": 0.5, "/fraction": 0.4}.items():
        _seed(key, value)
    leaf = StartRow("Start", context)
    leaf.setup_ports(port_remappings={"radius": "/radius", "spacing": "/spacing", "spacing_fraction": "/fraction", "filter": "/filter", "book": "/book"})
    leaf.tick_once()
    assert py_trees.blackboard.Blackboard.get("/filter").radius == pytest.approx(0.2)
    assert [(e.radius, e.spacing, e.estimated) for e in seen] == [(pytest.approx(0.2), 0.5, False)]


def test_filter_detections_narrows_the_window_once_the_row_shows_its_spacing(context):
    seen = _narrowings(context)
    cluster = ClusterFilter(0.3, min_hits=0)
    cluster.update_many([TrunkDetection(0.0, 0.5 * k, 0.0) for k in range(4)])
    row = RowLine((0.0, 0.0), (1.0, 0.0), inlier_ids=tuple(t.id for t in cluster.confirmed()))
    _seed("/filter", cluster)
    _seed("/detections", [])
    _seed("/fraction", 0.4)
    leaf = FilterDetections("Filter", context)
    leaf.setup_ports(port_remappings={"detections": "/detections", "filter": "/filter", "spacing_fraction": "/fraction", "tracks": "/tracks"})
    leaf.tick_once()
    assert cluster.radius == 0.3 and not seen  # no row fitted yet: nothing to estimate from
    _seed("/row", row)
    _seed("/detections", [TrunkDetection(0.0, 0.75, 0.0)])  # a post a quarter metre from two vines
    leaf.setup_ports(port_remappings={"detections": "/detections", "filter": "/filter", "row": "/row", "spacing_fraction": "/fraction", "tracks": "/tracks"})
    leaf.tick_once()
    assert cluster.radius == pytest.approx(0.2) and [(e.spacing, e.estimated) for e in seen] == [(pytest.approx(0.5), True)]
    assert len(cluster) == 5  # narrowed before the post's detection was merged: its own track


def test_the_gap_look_takes_no_post_outside_the_narrowed_window(context):
    # a 0.5 m row: the end look expects a vine one spacing past the last (x = 1.5); the row's
    # end post stands a quarter metre short of it, inside the 0.3 m look radius, and was
    # taken for a vine (posts_close seed 1: a false vine). The window narrowed to 0.3
    # spacings (0.15 m) bounds the radius.
    post = VineTrack(7, 1.25, 0.0, 6, 0.01, True)
    _seed("/expected", (1.5, 0.0))
    _seed("/tracks", [post])
    _seed("/book", VineBook())
    ports = {"expected": "/expected", "tracks": "/tracks", "book": "/book", "filter": "/filter", "vine": "/vine"}
    for window, found in ((0.3, True), (0.15, False)):
        _seed("/filter", ClusterFilter(window, min_hits=0))
        leaf = SelectGapVine("SelectEndVine", context)
        leaf.setup_ports(port_remappings=ports)
        leaf.tick_once()
        assert (leaf.status == Status.SUCCESS) is found, f"window {window}"
