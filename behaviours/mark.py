"""Recording what happened to a vine: the row's vine book and, when open, the ledger.

:func:`mark_vine` is the one place a vine's status changes. It commits the change to
the run's ledger first (``context.services["ledger"]``, a
:class:`~vinum_bt.mission.ledger.RowLedger`, when the run has one), so the record is
on disk before the tree acts on it, then writes the
:class:`~vinum_bt.geometry.vine_book.VineBook`. A final outcome stands: once a vine
is pruned, skipped or failed, later marks leave it alone (so the skip path after an
operator's skip, or after a vine refused on resume, changes nothing).

* ``MarkVine`` marks the current vine ``reached``, ``pruned``, ``skipped`` or
  ``failed`` with a reason. Any status but pending makes the vine *handled*:
  ``SelectNextVine`` never picks it again, which is how one unreachable vine never
  ends the row. A vine marked reached is announced with a ``reached`` event (the
  simulator scores the arrival at that moment). Skipped and failed vines are announced with a ``skipped`` event.
* ``ClaimVine`` opens a visit: it links the vine to its ledger record (re-associated by
  position on a resumed row) and FAILS for a vine the ledger already holds as pruned,
  skipped or failed, marking it so in the book (a ``resumed`` event): such a vine is
  never approached again.
"""

from __future__ import annotations

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.errors import VinumError
from vinum_bt.events import Reached, Resumed, Skipped
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.types import FINAL, VineRecord, VineStatus, VineTrack

__all__ = ["mark_vine", "MarkVine", "ClaimVine"]

_MARKABLE = ("reached", "pruned", "skipped", "failed")


def _mark_book(leaf: MissionLeaf, vine: VineTrack, book: VineBook, status: VineStatus, reason: str) -> VineRecord:
    record = book.mark(vine.id, vine.x, vine.y, status, leaf.context.now(), reason)
    leaf.context.show("vines", book.records())
    return record


def mark_vine(leaf: MissionLeaf, vine: VineTrack, book: VineBook, status: VineStatus, reason: str = "") -> VineRecord:
    """Commit ``status`` for ``vine`` (ledger first, then the book) unless its outcome is final."""
    current = book.get(vine.id)
    if current is not None and current.status in FINAL:
        return current
    ledger = leaf.context.services.get("ledger")
    if ledger is not None:
        ledger.record(vine.id, vine.x, vine.y, status, leaf.context.now(), reason)
    record = _mark_book(leaf, vine, book, status, reason)
    if status is VineStatus.REACHED and (current is None or current.status is VineStatus.PENDING):
        leaf.emit(Reached(vine_id=vine.id, x=vine.x, y=vine.y))
    if status in (VineStatus.SKIPPED, VineStatus.FAILED):
        leaf.emit(Skipped(vine_id=vine.id, x=vine.x, y=vine.y, status=status.value, reason=reason))
    return record


class MarkVine(MissionLeaf):
    """Mark the vine reached / pruned / skipped / failed (with a reason) in the ledger and vine book."""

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
        reason = self.get_input("reason")
        record = mark_vine(self, vine, self.get_input("book"), VineStatus(status), reason)
        self.feedback_message = f"vine {vine.id}: {record.status.value}" + (f" ({record.reason})" if record.reason else "")
        return Status.SUCCESS


class ClaimVine(MissionLeaf):
    """Link the vine to the ledger; FAILURE for a vine the ledger says is already done."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine about to be visited"),
        "book": PortInformation(VineBook, description="the row's vine book"),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        ledger = self.context.services.get("ledger")
        if ledger is None:
            self.feedback_message = "no ledger"
            return Status.SUCCESS
        vine: VineTrack = self.get_input("vine")
        record = ledger.claim(vine.id, vine.x, vine.y, self.context.now())
        if record.status in FINAL:
            reason = f"{record.status.value} in an earlier run" + (f" ({record.reason})" if record.reason else "")
            _mark_book(self, vine, self.get_input("book"), record.status, reason)
            self.emit(Resumed(vine_id=vine.id, ledger_id=record.id, status=record.status.value, reason=record.reason))
            self.feedback_message = f"vine {vine.id} = ledger vine {record.id}, {reason}: not visited again"
            return Status.FAILURE
        unfinished = ledger.prune_open(vine.id)
        self.feedback_message = f"vine {vine.id} = ledger vine {record.id} ({record.status.value})" + (", finishing an interrupted pruning cycle" if unfinished else "")
        return Status.SUCCESS
