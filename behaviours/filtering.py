"""Filtering detections: merging them into vine tracks (Algorithm 1) and confirming vines.

:func:`feed_filter` is the one place detections enter the row's clustering filter; it
publishes a ``vine_confirmed`` mission event for each track that crosses ``min_hits``
(in vine-number order: the filter numbers vines along the row as they are confirmed)
and shows every track to the viewers. Each batch of detections carries the robot's
position as its viewpoint, so a filter built with ``min_views > 1`` confirms a vine
only once it was seen from several places. ``FilterDetections`` (after ``DetectTrunks``)
and ``InitialSearch`` both use it.

The window ``r`` suits one spacing and not every other: 0.3 m keeps the vines of a
0.8 m row apart, but in a 0.5 m row a row post (or a post-like false detection) stands
0.25 m from a vine, inside it, and the two are averaged into one track between them.
``FilterDetections`` therefore narrows the filter to ``spacing_fraction`` of the row's
spacing once that is known: the ``spacing`` prior, or else the gaps between the
confirmed vines on the fitted row (:func:`~vinum_bt.geometry.row_gaps.row_spacing`).
It only narrows (a row with its spacing unknown keeps ``r``), and announces it with a
``cluster_narrowed`` event. ``StartRow`` applies a known spacing from the start.
"""

from __future__ import annotations

from collections.abc import Sequence

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.events import ClusterNarrowed, VineConfirmed
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.row_gaps import row_spacing
from vinum_bt.types import RowLine, TrunkDetection, VineTrack
from vinum_bt.validate import Range

__all__ = ["feed_filter", "narrow_to_spacing", "FilterDetections"]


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


def narrow_to_spacing(leaf: MissionLeaf, cluster: ClusterFilter, spacing: float, fraction: float, *, estimated: bool) -> None:
    """Narrow ``cluster`` to ``fraction`` of ``spacing`` (either 0: nothing); announce it if the window shrank."""
    if fraction > 0 and spacing > 0 and cluster.narrow(fraction * spacing):
        leaf.emit(ClusterNarrowed(radius=cluster.radius, spacing=spacing, estimated=estimated))


class FilterDetections(MissionLeaf):
    """Merge the latest detections into the row's clustering filter; output the confirmed vines."""

    INPUT_PORTS = {
        "detections": PortInformation(list[TrunkDetection], description="detections to merge (from DetectTrunks)"),
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter (from StartRow)"),
        "row": PortInformation(RowLine, required=False, description="the row fitted so far: its confirmed vines give the spacing when no prior does"),
        "spacing": PortInformation(float, description="layout prior: the vine spacing (m); 0 unknown", default_value=0.0),
        "spacing_fraction": PortInformation(float, description="narrow the clustering window to this fraction of the spacing once it is known; 0 never", default_value=0.0),
    }
    OUTPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="every confirmed vine (hits > min_hits), in id order"),
    }
    PORT_RANGES = {"spacing": Range(0.0, 20.0), "spacing_fraction": Range(0.0, 0.5)}

    def update(self) -> Status:
        cluster: ClusterFilter = self.get_input("filter")
        fraction, spacing = float(self.get_input("spacing_fraction")), float(self.get_input("spacing"))
        row: RowLine | None = self.optional_input("row")
        if fraction > 0 and spacing <= 0 and row is not None:
            on_row = set(row.inlier_ids)
            estimate = row_spacing([(t.x, t.y) for t in cluster.confirmed() if t.id in on_row], row)
            narrow_to_spacing(self, cluster, estimate or 0.0, fraction, estimated=True)
        confirmed = feed_filter(self, cluster, self.get_input("detections"))
        self._set_output("tracks", confirmed)
        self.feedback_message = f"{len(confirmed)} confirmed vine(s)"
        return Status.SUCCESS
