"""The initial search: look until enough vines of the row are confirmed, or give up.

The paper's mission starts by searching for the lines of the row: the robot stands
at the row's start and keeps detecting, every detection going through the clustering
filter, until the filter has confirmed ``min_vines`` trunks (enough for a row line,
which the next leaf fits). It never blocks: one frame per tick at most, and a slow
detector runs in the background (:class:`behaviours.detect.TrunkSensing`). After
``timeout`` mission seconds without enough vines it fails with a ``fault`` event.

Standing still, every sighting comes from one viewpoint, so a filter asking for
several (``min_views`` > 1, :class:`~vinum_bt.geometry.clustering.ClusterFilter`)
confirms nothing. With ``step`` != 0 the search walks that far along the robot's
heading once its first frame is in (negative: backwards, still facing down the row;
aimed through the controller's stopping band, :func:`~vinum_bt.geometry.arrival.step_goal`),
detecting all the way, and succeeds only once the step is over (a ``search_step`` event when it starts): every vine in
view is then seen from two places.
"""

from __future__ import annotations

import math
from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf, cancel_unfinished
from behaviours.detect import DETECTOR_PORTS, TrunkSensing, sensing_from_ports
from behaviours.filtering import feed_filter
from vinum_bt.events import Fault, SearchStep
from vinum_bt.geometry.arrival import step_goal
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import Task
from vinum_bt.types import VineTrack

__all__ = ["InitialSearch"]


class InitialSearch(MissionLeaf):
    """Detect and filter frame after frame until ``min_vines`` vines are confirmed (or time out)."""

    INPUT_PORTS = {
        **DETECTOR_PORTS,
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter (from StartRow)"),
        "min_vines": PortInformation(int, description="confirmed vines needed before the row can be fitted", default_value=3),
        "timeout": PortInformation(float, description="mission seconds to search before FAILURE", default_value=30.0),
        "step": PortInformation(
            float, description="metres walked along the heading while searching (a second viewpoint for min_views 2); negative walks back, 0 stands still", default_value=0.0
        ),
    }
    OUTPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines found so far"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._sensing: TrunkSensing | None = None
        self._started = 0.0
        self._walk: Task | None = None
        self._walked = False

    def initialise(self) -> None:
        if self._sensing is None:
            self._sensing = sensing_from_ports(self)
        self._started = self.context.now()
        self._walk = None
        self._walked = float(self.get_input("step")) == 0

    def _step(self, seen: bool) -> None:
        """Start the search's step once a frame is in; note when it is over."""
        robot = self.context.robot
        if self._walk is None and seen:
            pose = robot.base_pose()
            step = float(self.get_input("step"))
            move = (step * math.cos(pose.yaw), step * math.sin(pose.yaw))
            goal = step_goal(pose, move, robot.profile.motion.goal_tolerance)
            self._walk = robot.navigate(goal)
            self.emit(SearchStep(distance=step, goal=(goal.x, goal.y)))
        elif self._walk is not None and self._walk.status().done:
            self._walked = True

    def update(self) -> Status:
        assert self._sensing is not None
        cluster: ClusterFilter = self.get_input("filter")
        needed = int(self.get_input("min_vines"))
        detections = self._sensing.poll()
        confirmed = feed_filter(self, cluster, detections) if detections is not None else cluster.confirmed()
        self._set_output("tracks", confirmed)
        if not self._walked:
            self._step(detections is not None)
        if len(confirmed) >= needed and self._walked:
            self.feedback_message = f"{len(confirmed)} vines confirmed"
            return Status.SUCCESS
        waited = self.context.now() - self._started
        if waited >= float(self.get_input("timeout")):
            self.feedback_message = f"only {len(confirmed)}/{needed} vines after {waited:.1f} s"
            self.emit(Fault(stage="initial_search", reason=self.feedback_message))
            return Status.FAILURE
        self.feedback_message = f"searching: {len(confirmed)}/{needed} vines, {len(cluster)} tracks" + ("" if self._walked else ", stepping")
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        cancel_unfinished(self._walk)
        self._walk = None
