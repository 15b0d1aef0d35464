"""The per-vine book: which vines the mission has handled, how, and why.

One :class:`~vinum_bt.types.VineRecord` per vine id, created the first time the vine is
marked. The mission keeps one book on the blackboard (behind the ``book`` port of the
leaves that read or mark it); :meth:`VineBook.handled_ids` is what the next-vine choice
excludes, so a vine once reached, pruned, skipped or failed is never approached again.
Statuses only move forward: a pruned vine stays pruned even if a later leaf marks it
reached.
"""

from __future__ import annotations

from collections.abc import Iterable

from vinum_bt.types import VineRecord, VineStatus, VineTrack

__all__ = ["VineBook"]

_FOUND = (VineStatus.REACHED, VineStatus.PRUNED, VineStatus.SKIPPED, VineStatus.FAILED)

_RANK = {VineStatus.PENDING: 0, VineStatus.MISSING: 1, VineStatus.REACHED: 1, VineStatus.FAILED: 2, VineStatus.SKIPPED: 2, VineStatus.PRUNED: 3}


class VineBook:
    """What happened to every vine of one row."""

    def __init__(self) -> None:
        self._records: dict[int, VineRecord] = {}

    def __len__(self) -> int:
        return len(self._records)

    def __contains__(self, vine_id: object) -> bool:
        return vine_id in self._records

    def mark(self, vine_id: int, x: float, y: float, status: VineStatus, t: float, reason: str = "") -> VineRecord:
        """Record ``status`` for the vine (created on first use); returns its record."""
        record = self._records.get(vine_id)
        if record is None:
            record = VineRecord(id=vine_id, x=x, y=y, first_seen=t)
            self._records[vine_id] = record
        if _RANK[status] >= _RANK[record.status]:
            record.status = status
            if reason:
                record.reason = reason
        record.x, record.y, record.updated = x, y, t
        record.times[status.value] = t
        return record

    def get(self, vine_id: int) -> VineRecord | None:
        """The vine's record, or None if it was never marked."""
        return self._records.get(vine_id)

    def handled_ids(self) -> set[int]:
        """Ids the mission must never approach again."""
        return {i for i, r in self._records.items() if r.status.handled}

    def records(self) -> list[VineRecord]:
        """Every record, in the order vines were first marked."""
        return list(self._records.values())

    def found(self, tracks: Iterable[VineTrack] = ()) -> list[tuple[float, float]]:
        """Where the vines the mission stood at are (reached, pruned, skipped, failed; not suspected missing).

        A record keeps where its vine was when it was marked, in the map frame of that
        moment; the closed loop later moves the map (the tracks) by the drift it
        measures, a few centimetres a vine and decimetres over a row. So a vine with
        one of ``tracks`` is where its track is now, in the frame the row line and
        the other tracks are in; the record's position is for a vine with no track.
        """
        return list(self.found_by_id(tracks).values())

    def found_by_id(self, tracks: Iterable[VineTrack] = ()) -> dict[int, tuple[float, float]]:
        """:meth:`found`, keyed by vine id."""
        now = {t.id: (t.x, t.y) for t in tracks}
        return {r.id: now.get(r.id, (r.x, r.y)) for r in self._records.values() if r.status in _FOUND}

    def count(self, status: VineStatus) -> int:
        """How many vines have ``status``."""
        return sum(1 for r in self._records.values() if r.status is status)
