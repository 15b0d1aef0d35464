"""Filtering detections: merging them into vine tracks (Algorithm 1) and confirming vines.

:func:`feed_filter` is the one place detections enter the row's clustering filter; it
publishes a ``vine_confirmed`` mission event for each track that crosses ``min_hits``
(in vine-number order: the filter numbers vines along the row as they are confirmed)
and shows every track to the viewers. Each batch of detections carries the robot's
position as its viewpoint, so a filter built with ``min_views > 1`` confirms a vine
only once it was seen from several places. ``FilterDetections`` (after ``DetectTrunks``)
and ``InitialSearch`` both use it.
"""

from __future__ import annotations

from collections.abc import Sequence

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.events import VineConfirmed
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.types import TrunkDetection, VineTrack

__all__ = ["feed_filter", "FilterDetections"]


def feed_filter(leaf: MissionLeaf, cluster: ClusterFilter, detections: Sequence[TrunkDetection]) -> list[VineTrack]:
    """Merge ``detections`` (seen from where the robot stands) into ``cluster``; announce new vines.

    Unconfirmed tracks gone stale are dropped first (:meth:`ClusterFilter.expire`);
    returns the confirmed vines.
    """
    cluster.expire(leaf.context.now())
    pose = leaf.context.robot.base_pose()
    updates = cluster.update_many(detections, viewpoint=(pose.x, pose.y))
    for track in sorted((cluster.track(u.track_id) for u in updates if u.confirmed_now), key=lambda t: t.id):
        leaf.emit(VineConfirmed(vine_id=track.id, x=track.x, y=track.y, hits=track.hits, spread=track.spread))
    leaf.context.show("tracks", cluster.tracks())
    return cluster.confirmed()


class FilterDetections(MissionLeaf):
    """Merge the latest detections into the row's clustering filter; output the confirmed vines."""

    INPUT_PORTS = {
        "detections": PortInformation(list[TrunkDetection], description="detections to merge (from DetectTrunks)"),
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter (from StartRow)"),
    }
    OUTPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="every confirmed vine (hits > min_hits), in id order"),
    }

    def update(self) -> Status:
        confirmed = feed_filter(self, self.get_input("filter"), self.get_input("detections"))
        self._set_output("tracks", confirmed)
        self.feedback_message = f"{len(confirmed)} confirmed vine(s)"
        return Status.SUCCESS
