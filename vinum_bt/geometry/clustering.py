"""The clustering filter of the paper (Algorithm 1, eq. 1) on a spatial hash grid.

Mask R-CNN sees the same trunk in many frames, each time at a slightly different
world position, and now and then sees a trunk where there is none. The filter turns
that stream of detections into one *track* per trunk: a detection within radius
``r`` of an existing track is merged into it by the rolling average of eq. 1::

    p = (p * a + q) / (a + 1);   a = a + 1

otherwise it starts a new track with ``a = 1``. A track is a *confirmed vine* once
``a > min_hits`` (the paper uses ``> 2``), so a one-off false positive never becomes a
waypoint.

Interpretation choices (the paper's pseudo-code is ambiguous; each choice is ours):

1. **Nearest track only.** Algorithm 1 merges the detection into *every* track whose
   window holds it and its window test names the wrong variables (``tpx``/``yx``).
   Merging one detection into two tracks counts it twice and drags neighbouring
   trunks together, so a detection is merged into the single nearest track within
   ``r`` (ties: the older, lower id).
2. **A disc, not a box.** The paper's window is the square ``|dx| <= r, |dy| <= r``;
   we use the disc ``dx^2 + dy^2 <= r^2`` so the result does not depend on how the map
   frame is rotated. (The transcription in :mod:`paper_clustering` keeps the box.)
3. **The window is centred on the track's current mean**, which moves as detections
   merge; tracks are never merged with each other afterwards, so ids stay stable.
4. **Confirmation is** ``hits > min_hits`` (strictly greater, as in the paper).
5. **Ids are vine numbers, along the row.** A track's ``id`` is 0 until it is
   confirmed; then it gets the next vine number (consecutive from ``first_id``, 1,
   never reused). The tracks one batch of detections confirms together
   (:meth:`ClusterFilter.update_many`, one camera frame) are numbered nearest the
   viewpoint first, so for a robot walking the row the numbers run along the row in
   the order a person counts the vines (#1 the first vine of the row). The filter's
   own key of a track (:attr:`FilterUpdate.track_id`, for :meth:`ClusterFilter.track`)
   is its creation order. A second filter in the same run (the other side of a row)
   starts after the first's ``last_id`` so the ids stay unique in the run's ledger.
6. **Spread** is the RMS distance of the merged detections from the track mean (the
   population standard deviation in 2-D), kept with Welford's update so it costs O(1);
   it is 0 for a single detection. A caller can distrust wide tracks.

Robustness to fog and clutter (ours, not the paper's; both off by default):

7. **Several viewpoints.** With ``min_views > 1`` a track is confirmed only once its
   detections came from at least ``min_views`` robot positions at least
   ``view_separation`` metres apart (the caller passes the viewpoint with each
   detection). A fog blob or a reflection seen from one standpoint, however many
   frames long, never becomes a vine; a real trunk is seen again as the robot walks.
8. **Stale tracks expire.** :meth:`ClusterFilter.expire` drops the tracks that are
   still unconfirmed and were last seen more than ``stale_after`` seconds ago, so
   one-off false positives do not pile up as the row goes by.

Accuracy (ours, off here and on in the shipped trees, ``range_weighting``):

9. **Near detections weigh more.** With ``range_weighting`` the rolling average is
   weighted: a detection seen from range ``z`` (its ``range_m``) weighs
   ``1 / max(z, 1)^4``, the inverse of a stereo or structured-light camera's depth
   variance (its noise grows as ``z^2``), so the view from 1 m of a trunk first seen
   at 3 m counts 81 times as much; eq. 1 becomes ``p = (p W + w q) / (W + w)``,
   ``W = W + w``. Off, every weight is 1: eq. 1 exactly. ``hits`` still counts
   detections; the spread is the weighted one (West's update).

Spatial hashing: tracks live in a dict keyed by the integer grid cell
``(floor(x / r), floor(y / r))``. Every track within ``r`` of a point lies in the 3 x 3
cells around the point's cell, so one update inspects a bounded number of tracks
(those in 9 cells) whether the filter holds 10 tracks or 100,000, provided trunks are
not packed closer than ``r`` (which the radius is chosen to avoid). A track whose mean
moves into another cell is re-filed, and every track is when the window narrows
(:meth:`ClusterFilter.narrow`: once a row's spacing is known).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from vinum_bt.types import TrunkDetection, VineTrack

__all__ = ["ClusterFilter", "FilterUpdate"]


@dataclass
class _Track:
    """Mutable state of one track (the public view is :class:`VineTrack`)."""

    key: int  # creation order, the filter's own handle
    id: int  # the vine number, 0 until confirmed
    x: float
    y: float
    hits: int
    weight: float  # the detections' summed weights (hits, without range weighting)
    m2: float  # weighted sum of squared distances from the mean (Welford / West), for the spread
    first_seen: float
    last_seen: float
    cell: tuple[int, int]
    views: list[tuple[float, float]]  # distinct viewpoints, kept until min_views are in


@dataclass(frozen=True)
class FilterUpdate:
    """What one detection did: the track it went to (the filter's key), and whether that track was new or just confirmed."""

    track_id: int
    created: bool
    confirmed_now: bool


class ClusterFilter:
    """Rolling-average clustering of trunk detections into stable, confirmed vine tracks.

    ``radius`` is the paper's window ``r`` in metres; ``min_hits`` the count a track must
    exceed to be confirmed; ``min_views`` the distinct viewpoints (``view_separation``
    metres apart) it needs; ``stale_after`` the seconds after which an unconfirmed
    track expires (0: never); ``range_weighting`` weighs near detections more. See the
    module docstring for every interpretation choice.
    """

    def __init__(
        self,
        radius: float,
        min_hits: int = 2,
        *,
        min_views: int = 1,
        view_separation: float = 0.3,
        stale_after: float = 0.0,
        first_id: int = 1,
        range_weighting: bool = False,
    ) -> None:
        if not (isinstance(radius, (int, float)) and math.isfinite(radius) and radius > 0):
            raise ValueError(f"radius must be a positive number of metres, got {radius!r}")
        if int(min_hits) != min_hits or min_hits < 0:
            raise ValueError(f"min_hits must be a non-negative integer, got {min_hits!r}")
        if int(min_views) != min_views or min_views < 1:
            raise ValueError(f"min_views must be a positive integer, got {min_views!r}")
        if not (math.isfinite(view_separation) and view_separation >= 0 and math.isfinite(stale_after) and stale_after >= 0):
            raise ValueError(f"view_separation and stale_after must be non-negative, got {view_separation!r}, {stale_after!r}")
        self.radius = float(radius)
        self.min_hits = int(min_hits)
        self.min_views = int(min_views)
        self.view_separation = float(view_separation)
        self.stale_after = float(stale_after)
        self.range_weighting = bool(range_weighting)
        self._r2 = self.radius * self.radius
        self._tracks: dict[int, _Track] = {}
        self._grid: dict[tuple[int, int], list[_Track]] = {}
        self._next_id = int(first_id)
        self._next_key = 1
        self._unnumbered: list[_Track] | None = None  # confirmed during a batch, numbered at its end

    def __len__(self) -> int:
        return len(self._tracks)

    @property
    def last_id(self) -> int:
        """The highest vine number given so far (``first_id - 1`` before the first confirmed vine)."""
        return self._next_id - 1

    def _cell(self, x: float, y: float) -> tuple[int, int]:
        return (math.floor(x / self.radius), math.floor(y / self.radius))

    def _nearest(self, x: float, y: float) -> _Track | None:
        # the cells of the square x +- r, y +- r: the neighbours of (x, y)'s own cell, and one more where a track r away
        # sits on a cell's border (a detection at -1e-82 and a track at r are two cells apart); a hair wider than r, for a
        # track whose squared distance rounds to r^2
        reach = self.radius * (1.0 + 1e-9)
        (x0, y0), (x1, y1) = self._cell(x - reach, y - reach), self._cell(x + reach, y + reach)
        best: _Track | None = None
        best_d2 = self._r2
        for gx in range(x0, x1 + 1):
            for gy in range(y0, y1 + 1):
                for track in self._grid.get((gx, gy), ()):
                    d2 = (track.x - x) ** 2 + (track.y - y) ** 2
                    if d2 < best_d2 or (d2 == best_d2 and (best is None or track.key < best.key)):
                        best, best_d2 = track, d2
        return best

    def _add_view(self, track: _Track, viewpoint: tuple[float, float] | None) -> None:
        if viewpoint is None or len(track.views) >= self.min_views:
            return
        if all(math.hypot(viewpoint[0] - vx, viewpoint[1] - vy) >= self.view_separation for vx, vy in track.views):
            track.views.append((float(viewpoint[0]), float(viewpoint[1])))

    def weight_of(self, range_m: float) -> float:
        """A detection's weight in the rolling average: 1, or ``1 / max(range_m, 1)^4`` with range weighting (1 when the range is unknown)."""
        if not self.range_weighting or not math.isfinite(range_m):
            return 1.0
        return 1.0 / max(range_m, 1.0) ** 4

    def update(self, x: float, y: float, stamp: float = 0.0, viewpoint: tuple[float, float] | None = None, weight: float = 1.0) -> FilterUpdate:
        """Feed one detection at world ``(x, y)`` seen from ``viewpoint`` with ``weight``; returns which track it joined."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"detection position must be finite, got ({x!r}, {y!r})")
        if not (math.isfinite(weight) and weight > 0):
            raise ValueError(f"detection weight must be positive, got {weight!r}")
        track = self._nearest(x, y)
        if track is None:
            cell = self._cell(x, y)
            track = _Track(self._next_key, 0, float(x), float(y), 1, float(weight), 0.0, stamp, stamp, cell, [])
            self._add_view(track, viewpoint)
            self._next_key += 1
            self._tracks[track.key] = track
            self._grid.setdefault(cell, []).append(track)
            confirmed = self._is_confirmed(track)
            if confirmed:
                self._confirm(track)
            return FilterUpdate(track.key, created=True, confirmed_now=confirmed)
        was_confirmed = self._is_confirmed(track)
        self._add_view(track, viewpoint)
        old_x, old_y = track.x, track.y
        total = track.weight + weight
        track.x += (x - old_x) * weight / total  # eq. 1 (weights 1: p = (p a + q) / (a + 1))
        track.y += (y - old_y) * weight / total
        track.m2 += weight * ((x - old_x) * (x - track.x) + (y - old_y) * (y - track.y))
        track.weight = total
        track.hits += 1
        track.last_seen = max(track.last_seen, stamp)
        cell = self._cell(track.x, track.y)
        if cell != track.cell:
            self._move_cell(track, cell)
        confirmed_now = not was_confirmed and self._is_confirmed(track)
        if confirmed_now:
            self._confirm(track)
        return FilterUpdate(track.key, created=False, confirmed_now=confirmed_now)

    def _move_cell(self, track: _Track, cell: tuple[int, int]) -> None:
        bucket = self._grid[track.cell]
        bucket.remove(track)
        if not bucket:
            del self._grid[track.cell]
        self._grid.setdefault(cell, []).append(track)
        track.cell = cell

    def _confirm(self, track: _Track) -> None:
        """Give a newly confirmed track its vine number (at the end of the batch, in one)."""
        if self._unnumbered is not None:
            self._unnumbered.append(track)
        else:
            track.id = self._next_id
            self._next_id += 1

    def transform(self, rotation: Sequence[Sequence[float]], translation: Sequence[float]) -> None:
        """Move every track by the rigid motion ``p -> rotation @ p + translation``.

        The closed-loop arrival measures how far the robot's map frame drifted over a
        walk (:func:`vinum_bt.geometry.arrival.relocate`); moving the tracks by the same
        motion keeps them where the camera will see their trunks next, so new
        detections merge into the right track instead of starting a duplicate.
        Hits, spreads and ids are kept.
        """
        (a, b), (c, d) = rotation
        tx, ty = translation
        for track in self._tracks.values():
            track.x, track.y = a * track.x + b * track.y + tx, c * track.x + d * track.y + ty
        self._refile()

    def narrow(self, radius: float) -> bool:
        """Shrink the window ``r`` to ``radius`` metres; never widens it. True if it shrank.

        Once a row's spacing is known, a radius fitted to a wide row can span the gap
        between a vine and a row post half a close spacing away, and their detections
        would be averaged into one track between the two (see
        :class:`behaviours.filtering.FilterDetections`). Tracks already merged stay
        merged; every later detection is matched with the narrower window.
        """
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"radius must be a positive number of metres, got {radius!r}")
        if radius >= self.radius:
            return False
        self.radius = float(radius)
        self._r2 = self.radius * self.radius
        self._refile()
        return True

    def _refile(self) -> None:
        """File every track again in the grid cell of its mean (after a move or a new radius)."""
        self._grid = {}
        for track in self._tracks.values():
            track.cell = self._cell(track.x, track.y)
            self._grid.setdefault(track.cell, []).append(track)

    def place(self, vine_id: int, x: float, y: float) -> None:
        """Put confirmed vine ``vine_id`` at ``(x, y)``: where a close look at its trunk, just before the walk to it, sees it.

        A track averages every detection since the trunk was first seen, some from far
        off or through fog, where the depth is a decimetre or more off; the sighting is
        a few frames at close range. The vine handled is then where the arm worked, so
        the next vine, the row's posts and its gaps are judged from there. Hits, spread
        and weight are kept (KeyError for an unknown vine).
        """
        track = next((t for t in self._tracks.values() if t.id == vine_id and vine_id), None)
        if track is None:
            raise KeyError(f"no confirmed vine {vine_id}")
        track.x, track.y = float(x), float(y)
        cell = self._cell(track.x, track.y)
        if cell != track.cell:
            self._move_cell(track, cell)

    def update_many(self, detections: Iterable[TrunkDetection], viewpoint: tuple[float, float] | None = None) -> list[FilterUpdate]:
        """Feed detections (all seen from ``viewpoint``) in order; one :class:`FilterUpdate` each.

        The vines the batch confirms are numbered nearest ``viewpoint`` first (see the
        module docstring, choice 5).
        """
        self._unnumbered = []
        try:
            updates = [self.update(d.x, d.y, d.stamp, viewpoint, self.weight_of(d.range_m)) for d in detections]
        finally:
            confirmed, self._unnumbered = self._unnumbered, None
            if viewpoint is not None:
                confirmed.sort(key=lambda t: (math.hypot(t.x - viewpoint[0], t.y - viewpoint[1]), t.key))
            for track in confirmed:
                self._confirm(track)
        return updates

    def expire(self, now: float) -> list[int]:
        """Drop unconfirmed tracks last seen more than ``stale_after`` seconds before ``now``; their keys."""
        if self.stale_after <= 0:
            return []
        stale = [t for t in self._tracks.values() if not self._is_confirmed(t) and now - t.last_seen > self.stale_after]
        for track in stale:
            del self._tracks[track.key]
            bucket = self._grid[track.cell]
            bucket.remove(track)
            if not bucket:
                del self._grid[track.cell]
        return [t.key for t in stale]

    def _is_confirmed(self, track: _Track) -> bool:
        return track.hits > self.min_hits and (self.min_views <= 1 or len(track.views) >= self.min_views)

    def _view(self, track: _Track) -> VineTrack:
        spread = math.sqrt(max(track.m2, 0.0) / track.weight)
        return VineTrack(track.id, track.x, track.y, track.hits, spread, self._is_confirmed(track), track.first_seen, track.last_seen)

    def track(self, track_id: int) -> VineTrack:
        """The current state of the track with key ``track_id`` (a :class:`FilterUpdate`'s; KeyError if unknown)."""
        return self._view(self._tracks[track_id])

    def tracks(self) -> list[VineTrack]:
        """Every track, confirmed (by vine number) first, then the unconfirmed ones (id 0) by age."""
        return [self._view(t) for t in sorted(self._tracks.values(), key=lambda t: (t.id == 0, t.id, t.key))]

    def confirmed(self) -> list[VineTrack]:
        """The confirmed vines (``hits > min_hits``), in vine-number order."""
        return [self._view(t) for t in sorted(self._tracks.values(), key=lambda t: t.id) if t.id]
