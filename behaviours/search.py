"""The initial search: look until enough vines of the row are confirmed, or give up.

The paper's mission starts by searching for the lines of the row: the robot stands
at the row's start and keeps detecting, every detection going through the clustering
filter, until the filter has confirmed ``min_vines`` trunks (enough for a row line,
which the next leaf fits). It never blocks: one frame per tick at most, and a slow
detector runs in the background (:class:`behaviours.detect.TrunkSensing`). After
``timeout`` mission seconds without enough vines it fails with a ``fault`` event.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.detect import DETECTOR_PORTS, TrunkSensing, sensing_from_ports
from behaviours.filtering import feed_filter
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import VineTrack

__all__ = ["InitialSearch"]


class InitialSearch(MissionLeaf):
    """Detect and filter frame after frame until ``min_vines`` vines are confirmed (or time out)."""

    INPUT_PORTS = {
        **DETECTOR_PORTS,
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter (from StartRow)"),
        "min_vines": PortInformation(int, description="confirmed vines needed before the row can be fitted", default_value=3),
        "timeout": PortInformation(float, description="mission seconds to search before FAILURE", default_value=30.0),
    }
    OUTPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines found so far"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._sensing: TrunkSensing | None = None
        self._started = 0.0

    def initialise(self) -> None:
        if self._sensing is None:
            self._sensing = sensing_from_ports(self)
        self._started = self.context.now()

    def update(self) -> Status:
        assert self._sensing is not None
        cluster: ClusterFilter = self.get_input("filter")
        needed = int(self.get_input("min_vines"))
        detections = self._sensing.poll()
        confirmed = feed_filter(self, cluster, detections) if detections is not None else cluster.confirmed()
        self._set_output("tracks", confirmed)
        if len(confirmed) >= needed:
            self.feedback_message = f"{len(confirmed)} vines confirmed"
            return Status.SUCCESS
        waited = self.context.now() - self._started
        if waited >= float(self.get_input("timeout")):
            self.feedback_message = f"only {len(confirmed)}/{needed} vines after {waited:.1f} s"
            self.emit("fault", stage="initial_search", reason=self.feedback_message)
            return Status.FAILURE
        self.feedback_message = f"searching: {len(confirmed)}/{needed} vines, {len(cluster)} tracks"
        return Status.RUNNING
