"""Ending the row: the summary once no vine is left ahead, even after looking ahead.

``RowComplete`` reports the vine book as a ``row_complete`` mission event (how many
vines were pruned, reached, skipped or failed, and the confirmed vines never
visited) and succeeds. The tree reaches it only after ``SelectNextVine`` has found
nothing, the robot has walked the look-ahead and detected again, and still nothing.
"""

from __future__ import annotations

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.types import VineStatus, VineTrack

__all__ = ["RowComplete"]


class RowComplete(MissionLeaf):
    """Publish the row summary (``row_complete``) and succeed."""

    INPUT_PORTS = {
        "book": PortInformation(VineBook, description="the row's vine book"),
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines", default_value=[]),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        book: VineBook = self.get_input("book")
        counts = {s.value: book.count(s) for s in VineStatus if s is not VineStatus.PENDING}
        unvisited = sorted(t.id for t in self.get_input("tracks") if t.id not in book)
        self.emit("row_complete", counts=counts, vines=len(book), unvisited=unvisited, records=book.records())
        self.feedback_message = ", ".join(f"{n} {s}" for s, n in counts.items() if n) or "no vines"
        return Status.SUCCESS
