"""Recording what happened to a vine in the row's vine book.

``MarkVine`` writes a status (``reached``, ``pruned``, ``skipped`` or ``failed``) and a
reason for the current vine into the :class:`~vinum_bt.geometry.vine_book.VineBook`.
Any status other than pending makes the vine *handled*: ``SelectNextVine`` never picks
it again, which is how the tree's skip path keeps one unreachable vine from ending the
row. Skipped and failed vines are announced with a ``skipped`` event (with the reason);
viewers see the whole book under ``vines``.
"""

from __future__ import annotations

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.errors import VinumError
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.types import VineStatus, VineTrack

__all__ = ["MarkVine"]

_MARKABLE = ("reached", "pruned", "skipped", "failed")


class MarkVine(MissionLeaf):
    """Mark the vine reached / pruned / skipped / failed (with a reason) in the vine book."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine to mark"),
        "book": PortInformation(VineBook, description="the row's vine book"),
        "status": PortInformation(str, description="reached, pruned, skipped or failed"),
        "reason": PortInformation(str, description="why (shown in the ledger and report), e.g. 'unreachable'", default_value=""),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        status = self.get_input("status")
        if status not in _MARKABLE:
            raise VinumError(f"{self.name}: cannot mark a vine '{status}'", hint=f"use one of: {', '.join(_MARKABLE)}")
        vine: VineTrack = self.get_input("vine")
        book: VineBook = self.get_input("book")
        reason = self.get_input("reason")
        record = book.mark(vine.id, vine.x, vine.y, VineStatus(status), self.context.now(), reason)
        if status in ("skipped", "failed"):
            self.emit("skipped", vine_id=vine.id, x=vine.x, y=vine.y, status=status, reason=reason)
        self.context.show("vines", book.records())
        self.feedback_message = f"vine {vine.id}: {record.status.value}" + (f" ({reason})" if reason else "")
        return Status.SUCCESS
