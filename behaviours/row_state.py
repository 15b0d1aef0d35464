"""Starting a row: the mutable mission state the other leaves share.

Two objects live on the blackboard for the whole row and are wired by ``{key}`` in the
tree file: the clustering filter (:class:`~vinum_bt.geometry.clustering.ClusterFilter`,
holding every track) and the vine book (:class:`~vinum_bt.geometry.vine_book.VineBook`,
holding what was done to each vine). ``StartRow`` creates both, so the filter's radius
``r`` and ``min_hits`` are tree params rather than literals in a leaf; with the
``spacing`` prior known it narrows the radius to ``spacing_fraction`` of it at once
(:func:`behaviours.filtering.narrow_to_spacing`). A second row
started in the same run (the other side of a row) numbers its tracks after the
first's (the filters are kept in ``context.services["row_filters"]``), so vine ids are
unique in the run and its ledger.
"""

from __future__ import annotations

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.filtering import narrow_to_spacing
from vinum_bt.errors import VinumError
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.validate import Range

__all__ = ["StartRow"]


class StartRow(MissionLeaf):
    """Create a fresh clustering filter and vine book for a new row."""

    INPUT_PORTS = {
        "radius": PortInformation(float, description="clustering window r (metres): a detection this close to a track merges into it", default_value=0.3),
        "min_hits": PortInformation(int, description="a track is a confirmed vine once its hit count exceeds this (the paper: 2)", default_value=2),
        "min_views": PortInformation(int, description="distinct robot positions a vine must be seen from before it is confirmed (1: any)", default_value=1),
        "view_separation": PortInformation(float, description="two viewpoints count as distinct this far apart (metres)", default_value=0.3),
        "stale_after": PortInformation(float, description="an unconfirmed track not seen for this long (mission seconds) is dropped; 0 never", default_value=0.0),
        "range_weighting": PortInformation(
            bool, description="weigh each detection by 1/range^4 (depth noise grows as range^2) in the rolling average; false: the paper's equal weights", default_value=False
        ),
        "spacing": PortInformation(float, description="layout prior: the vine spacing (m); 0 unknown", default_value=0.0),
        "spacing_fraction": PortInformation(
            float, description="with the spacing known, the window is at most this fraction of it (see FilterDetections); 0 off", default_value=0.0
        ),
    }
    PORT_RANGES = {"spacing": Range(0.0, 20.0), "spacing_fraction": Range(0.0, 0.5)}
    OUTPUT_PORTS = {
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter (shared with InitialSearch and FilterDetections)"),
        "book": PortInformation(VineBook, description="the row's vine book (shared with SelectNextVine, MarkVine, RowComplete)"),
    }

    def update(self) -> Status:
        radius, min_hits = float(self.get_input("radius")), int(self.get_input("min_hits"))
        earlier: list[ClusterFilter] = self.context.services.setdefault("row_filters", [])
        try:
            cluster = ClusterFilter(
                radius,
                min_hits,
                min_views=int(self.get_input("min_views")),
                view_separation=float(self.get_input("view_separation")),
                stale_after=float(self.get_input("stale_after")),
                first_id=1 + max((f.last_id for f in earlier), default=0),
                range_weighting=bool(self.get_input("range_weighting")),
            )
        except ValueError as exc:
            raise VinumError(f"{self.name}: {exc}", hint="set the tree params cluster_radius, min_hits, min_views, view_separation, stale_after") from None
        narrow_to_spacing(self, cluster, float(self.get_input("spacing")), float(self.get_input("spacing_fraction")), estimated=False)
        earlier.append(cluster)
        self._set_output("filter", cluster)
        self._set_output("book", VineBook())
        self.feedback_message = f"r={radius:g} m, confirmed when hits > {min_hits}"
        return Status.SUCCESS
