"""Ending the row: the summary once no vine is left ahead, and whether the row is complete.

``RowComplete`` reports the vine book as a ``row_complete`` mission event (how many
vines were pruned, reached, skipped, failed or suspected missing, the confirmed vines
never visited) and succeeds. The tree reaches it only after ``SelectNextVine`` has
found nothing, the robot has walked the look-ahead and detected again, and still nothing.

Confirmed vines within ``same_vine_radius`` of a handled one, or in line with one and
within ``same_vine_fraction`` of the row's spacing along it, are that vine seen twice or
the row post beside it (as ``SelectNextVine`` takes them), not vines left unvisited.

It also judges the row. Where the row's spacing says a vine should stand between the
vines handled (a gap longer than ``gap_factor`` spacings) or after them (fewer than
``expected_vines``) it records a *suspected-missing* vine at the expected position,
in the vine book and the ledger (:func:`vinum_bt.geometry.row_gaps.suspected_missing`).
The row is **complete** when no more than ``max_skipped`` vines were skipped,
``max_failed`` failed, ``max_missing`` are suspected missing, no confirmed vine on the
row was left unvisited (within ``lateral_tolerance`` of the polyline through the vines
handled, or of the row line beyond them, and not level with a vine handled -- less than a third
of a spacing from it along the row, where no other vine can stand -- or past the last vine on the curve through
the vines handled: a row bending away from a straight line,
:func:`~vinum_bt.geometry.row_gaps.continuing_the_row`), no line of unvisited confirmed trunks (at least
``min_line``, and three quarters as many as the vines handled: a rival row, not three
stakes that happen to line up) runs parallel to the row within ``beside`` metres of it (the row line may have
followed clutter while the vines stood beside it; with ``spacing`` known, only a line
that keeps it), no two vines handled stand nearer each other along the row than
``crowded_fraction`` of its spacing (one of them was a stake or a post:
:func:`~vinum_bt.geometry.row_gaps.crowded`), and at least ``expected_vines``
(when known) were handled.
An incomplete row still succeeds -- the tree goes on, e.g. to the other side -- but
the leaf tells the runner (:meth:`~vinum_bt.runner.context.MissionContext.incomplete`),
so the run ends ``incomplete`` with exit code 4 and the headline says what is missing.
"""

from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.next_vine import SAME_VINE_PORTS, SAME_VINE_RANGES, in_line_reach
from vinum_bt.events import RowCompleted, SuspectedMissing
from vinum_bt.geometry.linefit import perpendicular_distances
from vinum_bt.geometry.next_vine import LATERAL_TOLERANCE, same_trunk_ids
from vinum_bt.geometry.row_gaps import beside_a_vine, continuing_the_row, crowded, distance_from_row, row_spacing, spacing_agreement, suspected_missing
from vinum_bt.geometry.row_ransac import ransac_inliers
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.types import RowLine, VineStatus, VineTrack
from vinum_bt.validate import Range

__all__ = ["RowComplete"]


class RowComplete(MissionLeaf):
    """Publish the row summary (``row_complete``), record suspected-missing vines, judge completeness; succeed."""

    INPUT_PORTS = {
        "book": PortInformation(VineBook, description="the row's vine book"),
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines", default_value=[]),
        "row": PortInformation(RowLine, required=False, description="the working row line (for gaps and unvisited vines on it)"),
        "lateral_tolerance": PortInformation(float, description="confirmed vines within this distance (m) of the row line belong to it", default_value=LATERAL_TOLERANCE),
        "gap_factor": PortInformation(float, description="a gap longer than this many spacings between handled vines holds a suspected-missing vine", default_value=1.5),
        "expected_vines": PortInformation(int, description="vines the row holds when known (0: unknown); fewer found counts as missing", default_value=0),
        "beside": PortInformation(
            float, description="a line of unvisited confirmed trunks parallel to the row within this distance (m) makes the row suspect; 0 never", default_value=1.0
        ),
        "min_line": PortInformation(int, description="unvisited trunks such a line must hold", default_value=3),
        "crowded_fraction": PortInformation(
            float,
            description="two vines handled nearer each other along the row than this many spacings are not both vines (a stake, a post): the row is incomplete; 0 never",
            default_value=0.33,
        ),
        **SAME_VINE_PORTS,
        "max_skipped": PortInformation(int, description="skipped vines a complete row may have", default_value=0),
        "max_failed": PortInformation(int, description="vines whose pruning failed that a complete row may have", default_value=0),
        "max_missing": PortInformation(int, description="suspected-missing vines a complete row may have (a row with known dead plants)", default_value=0),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    PORT_RANGES = {
        "lateral_tolerance": Range(0.0, 10.0, positive=True),
        "gap_factor": Range(1.01, 10.0),
        "expected_vines": Range(0, 100_000, integer=True),
        "beside": Range(0.0, 10.0),
        "min_line": Range(2, 100_000, integer=True),
        "crowded_fraction": Range(0.0, 0.95),
        "max_skipped": Range(0, 100_000, integer=True),
        "max_failed": Range(0, 100_000, integer=True),
        "max_missing": Range(0, 100_000, integer=True),
        **SAME_VINE_RANGES,
    }

    def update(self) -> Status:
        book: VineBook = self.get_input("book")
        tracks: list[VineTrack] = self.get_input("tracks")
        row: RowLine | None = self.optional_input("row")
        in_line = in_line_reach(self, book, tracks, row)
        seen_twice = same_trunk_ids(tracks, book.handled_ids(), float(self.get_input("same_vine_radius")), row, in_line)
        unvisited = sorted(t.id for t in tracks if t.id not in book and t.id not in seen_twice)
        on_row: list[int] = []
        beside: list[int] = []
        missing: list[tuple[float, float]] = []
        crowded_ids: list[list[int]] = []
        if row is not None:
            found_by_id = book.found_by_id(tracks)
            ids, found = list(found_by_id), list(found_by_id.values())
            crowded_ids = [[ids[a], ids[b]] for a, b in crowded(found, row, float(self.get_input("spacing")), float(self.get_input("crowded_fraction")))]
            on_row = self._on_row([t for t in tracks if t.id in unvisited], row, found)
            handled = len(found)
            beside = self._line_beside([t for t in tracks if t.id in unvisited and t.id not in on_row], row, handled)
            missing = suspected_missing(
                found, row, spacing=float(self.get_input("spacing")), factor=float(self.get_input("gap_factor")), expected_vines=int(self.get_input("expected_vines"))
            )
            self._record_missing(book, missing)
        counts = {s.value: book.count(s) for s in VineStatus if s is not VineStatus.PENDING}
        problems = self._problems(book, on_row)
        if crowded_ids:
            pairs_text = ", ".join(f"{a} and {b}" for a, b in crowded_ids)
            problems.append(
                f"vines {pairs_text} were handled less than {float(self.get_input('crowded_fraction')):.2f} spacings apart along the row: one of each pair is no vine of its own (a stake, a post, a trunk handled twice)"
            )
        if beside:
            problems.append(f"a line of {len(beside)} confirmed trunks beside the row was never visited (tracks {', '.join(map(str, beside))}): the row may have followed clutter")
        complete = not problems
        headline = "row complete: " + (", ".join(f"{n} {s.replace('_', ' ')}" for s, n in counts.items() if n) or "no vines")
        if not complete:
            headline = "ROW INCOMPLETE: " + "; ".join(problems)
            self.context.incomplete(headline)
        self.emit(
            RowCompleted(
                counts=counts,
                vines=len(book),
                unvisited=unvisited,
                unvisited_on_row=on_row,
                unvisited_beside=beside,
                missing=[list(p) for p in missing],
                complete=complete,
                headline=headline,
                records=book.records(),
                crowded=crowded_ids or None,
            )
        )
        self.feedback_message = headline
        return Status.SUCCESS

    def _on_row(self, tracks: list[VineTrack], row: RowLine, found: list[tuple[float, float]]) -> list[int]:
        """Ids of the unvisited ``tracks`` on the row: near it (the vines ``found``, or its line beyond them), or past its last vine on their curve."""
        if not tracks:
            return []
        tolerance = float(self.get_input("lateral_tolerance"))
        points = [(t.x, t.y) for t in tracks]
        spacing = float(self.get_input("spacing")) or row_spacing(found, row) or 1.0
        near = (distance_from_row(found, points, row) <= tolerance) & ~beside_a_vine(found, points, row, spacing / 3)
        bending = set(continuing_the_row(found, points, row, tolerance, 2.5 * spacing))
        return sorted(t.id for k, (t, n) in enumerate(zip(tracks, near, strict=True)) if n or k in bending)

    def _line_beside(self, tracks: list[VineTrack], row: RowLine, handled: int) -> list[int]:
        """Ids of the unvisited trunks (at least ``min_line`` and three quarters as many as were handled) lined up parallel to the row within ``beside`` m."""
        reach = float(self.get_input("beside"))
        need = max(int(self.get_input("min_line")), math.ceil(0.75 * handled))
        if reach <= 0 or len(tracks) < need:
            return []
        pts = np.array([[t.x, t.y] for t in tracks])
        near = perpendicular_distances(pts, np.array(row.point), np.array(row.direction)) <= reach
        if int(near.sum()) < need:
            return []
        candidates = [t for t, n in zip(tracks, near, strict=True) if n]
        mask = ransac_inliers(pts[near], 0.15, 200, np.random.default_rng(0), need, np.array(row.direction), math.radians(15))
        if mask is None:
            return []
        spacing = float(self.get_input("spacing"))
        if spacing > 0 and spacing_agreement(pts[near][mask], row, spacing) < 0.5:
            return []  # clutter that does not keep the row's known spacing
        return sorted(t.id for t, m in zip(candidates, mask, strict=True) if m)

    def _record_missing(self, book: VineBook, missing: list[tuple[float, float]]) -> None:
        ledger = self.context.services.get("ledger")
        now = self.context.now()
        taken = {r.id for r in book.records()}
        next_id = min([-1, *(i - 1 for i in taken if i < 0)])
        for x, y in missing:
            reason = "no vine found where the row's spacing expects one"
            if ledger is not None:
                ledger.suspected_missing(x, y, now, reason)
            book.mark(next_id, x, y, VineStatus.MISSING, now, reason)
            self.emit(SuspectedMissing(vine_id=next_id, x=x, y=y, reason=reason))
            next_id -= 1
        if missing:
            self.context.show("vines", book.records())

    def _problems(self, book: VineBook, on_row: list[int]) -> list[str]:
        problems = []
        for status, port in ((VineStatus.SKIPPED, "max_skipped"), (VineStatus.FAILED, "max_failed"), (VineStatus.MISSING, "max_missing")):
            records = [r for r in book.records() if r.status is status]
            if len(records) > int(self.get_input(port)):
                where = ", ".join(f"{r.id} at ({r.x:.2f}, {r.y:.2f})" for r in records)
                problems.append(f"{len(records)} vine(s) {status.value.replace('_', ' ')} ({where})")
        if on_row:
            problems.append(f"{len(on_row)} confirmed vine(s) on the row never visited (tracks {', '.join(map(str, on_row))})")
        expected = int(self.get_input("expected_vines"))
        found = len(book.found())
        if expected and found < expected:
            problems.append(f"{found} of the {expected} vines expected were found")
        return problems
