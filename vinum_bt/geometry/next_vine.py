"""Choosing the next vine, and the look-ahead walked before the row is declared done.

After a vine is handled the paper removes it from the list and goes to the closest
remaining one, until none is left. Taken literally, "closest" can send the robot back
to a vine it passed, or across the alley to the other row, so the choice is narrowed:

* only confirmed vines within ``lateral_tolerance`` metres of the working row line;
* never a handled one (reached, pruned, skipped or failed: the vine book's ids), nor
  one within ``same_vine_radius`` of a handled one: vines are planted a spacing apart,
  so two tracks closer than that are one trunk seen twice (odometry drift, or a
  partial view at the image edge repeated over a few still frames); nor, once the
  row's spacing is known (a prior, or the vines handled show it), one in line with a
  handled vine and nearer than a fraction of a spacing along the row
  (:func:`post_reach`): a row post stands between two vines, half a spacing from each,
  and a learned detector (or any detector, when the posts are wooden) takes it for a trunk;
* never one behind: its coordinate along the row must be at least the reference's
  minus ``behind_tolerance``. The reference is the **arm base** (the robot profile's
  arm mount on the current pose), which stands level with the vine just worked on;
  the body centre may be well behind it on a long robot;
* of those, the nearest ahead along the row (smallest along-row coordinate; ties go to
  the smaller Euclidean distance, then the lower id).

When none is left the row may still go on beyond what the camera confirmed so far, so
the mission walks ``distance`` metres further along the row (:func:`look_ahead_pose`:
same lateral offset from the line, heading down the row) and detects again before it
concludes that the row is complete.

Before a vine is given up (its visit failed), the mission steps back a short way
along the row (:func:`back_step_pose`: ``distance`` metres up the row, same offset
and heading), looks again and tries the vine once more: from further away the
camera sees the vine whole, and what blocked the first approach may have moved.

A robot working both sides of a row turns at its end (:func:`turn_around_pose`: a
little further on, heading reversed) and walks back along the other line.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence

import numpy as np

from vinum_bt.geometry.linefit import along, perpendicular_distances
from vinum_bt.geometry.row_gaps import row_spacing
from vinum_bt.types import Pose2D, RowLine, VineTrack, wrap_angle

POST_LATERAL = 0.15
"""How far (m) across the row from a vine a track still stands in line with it (a post on the row's wire)."""

LATERAL_TOLERANCE = 0.25
"""How far (m) from the row line a confirmed track may stand and still be this row's vine: further off it is another
row's, or clutter beside the row (0.4 before 2026-12-24, which took a track 0.37 m off a row fitted to 2 cm for a vine)."""

__all__ = [
    "tracks_near",
    "POST_LATERAL",
    "LATERAL_TOLERANCE",
    "post_reach",
    "same_trunk_ids",
    "candidates_ahead",
    "select_next_vine",
    "look_ahead_pose",
    "back_step_pose",
    "along_row_pose",
    "turn_around_pose",
]


def tracks_near(tracks: Sequence[VineTrack], points: Sequence[tuple[float, float]], radius: float) -> set[int]:
    """Ids of the tracks within ``radius`` m of any of ``points``."""
    done = np.asarray(points, dtype=float).reshape(-1, 2)
    if not len(done):
        return set()
    return {t.id for t in tracks if float(np.hypot(done[:, 0] - t.x, done[:, 1] - t.y).min()) <= radius}


def post_reach(found: Sequence[tuple[float, float]], row: RowLine, spacing: float = 0.0, fraction: float = 0.0) -> float:
    """How far (m) along ``row`` from a handled vine a track in line with it is a row post, not a vine: ``fraction`` of the row's spacing.

    The spacing is ``spacing`` when positive (a prior), else what the ``found`` vines
    show along ``row`` (:func:`~vinum_bt.geometry.row_gaps.row_spacing`); 0 (no reach)
    while it is unknown (fewer than three vines found). Vines stand a spacing apart,
    give or take their planting jitter; what stands in line with them half a spacing
    from one is the post between two vines.
    """
    known = spacing if spacing > 0 else row_spacing(found, row)
    return fraction * known if known else 0.0


def same_trunk_ids(tracks: Sequence[VineTrack], handled: Collection[int], radius: float, row: RowLine | None = None, in_line: float = 0.0) -> set[int]:
    """Ids of the unhandled tracks within ``radius`` m of a handled one (the same trunk seen twice), or in line with one and within ``in_line`` m of it along ``row`` (a row post).

    A trunk first confirmed from far off (a few centimetres of depth error per metre) and
    again from close by can leave two tracks a few decimetres apart; once one of them is
    handled the other is that vine, never a vine of its own. A track in line with a
    handled vine (less than :data:`POST_LATERAL` across the row from it: the wire runs
    through posts and trunks alike) nearer than a spacing along the row is the post
    between two vines. Clutter beside the row is neither, however near.
    """
    others = [t for t in tracks if t.id not in handled]
    done = [(t.x, t.y) for t in tracks if t.id in handled]
    ids = tracks_near(others, done, radius)
    if row is None or in_line <= 0 or not done or not others:
        return ids
    direction = np.array(row.direction, float)
    normal = np.array([-direction[1], direction[0]])
    rel = np.array([[t.x, t.y] for t in others])[:, None, :] - np.array(done)[None, :, :]
    posts = (np.abs(rel @ direction) < in_line) & (np.abs(rel @ normal) < POST_LATERAL)
    return ids | {t.id for t, hit in zip(others, posts.any(axis=1), strict=True) if hit}


def candidates_ahead(
    tracks: Sequence[VineTrack],
    row: RowLine,
    reference: tuple[float, float],
    handled: Collection[int],
    lateral_tolerance: float,
    behind_tolerance: float,
    same_vine_radius: float = 0.0,
    in_line: float = 0.0,
) -> list[VineTrack]:
    """The vines still to visit, nearest ahead first (see the module docstring)."""
    if not tracks:
        return []
    point, direction = np.array(row.point), np.array(row.direction)
    pts = np.array([[t.x, t.y] for t in tracks], dtype=float)
    s = along(pts, point, direction)
    s_ref = float(along(np.array([reference]), point, direction)[0])
    lateral = perpendicular_distances(pts, point, direction)
    seen_twice = same_trunk_ids(tracks, handled, same_vine_radius, row, in_line)
    keep = [
        k for k, t in enumerate(tracks) if t.confirmed and t.id not in handled and t.id not in seen_twice and lateral[k] <= lateral_tolerance and s[k] >= s_ref - behind_tolerance
    ]
    keep.sort(key=lambda k: (s[k], math.hypot(pts[k, 0] - reference[0], pts[k, 1] - reference[1]), tracks[k].id))
    return [tracks[k] for k in keep]


def select_next_vine(
    tracks: Sequence[VineTrack],
    row: RowLine,
    reference: tuple[float, float],
    handled: Collection[int],
    lateral_tolerance: float = LATERAL_TOLERANCE,
    behind_tolerance: float = 0.25,
    same_vine_radius: float = 0.0,
    in_line: float = 0.0,
) -> VineTrack | None:
    """The next vine to visit, or None when no unhandled confirmed vine lies ahead."""
    ahead = candidates_ahead(tracks, row, reference, handled, lateral_tolerance, behind_tolerance, same_vine_radius, in_line)
    return ahead[0] if ahead else None


def along_row_pose(row: RowLine, pose: Pose2D, distance: float) -> Pose2D:
    """``pose`` moved ``distance`` metres along the row (negative: back up it), heading down the row."""
    ux, uy = row.direction
    return Pose2D(pose.x + distance * ux, pose.y + distance * uy, row.heading)


def look_ahead_pose(row: RowLine, pose: Pose2D, distance: float) -> Pose2D:
    """The pose ``distance`` metres further down the row from ``pose``, at the same offset from the line."""
    if not distance > 0:
        raise ValueError(f"the look-ahead distance must be positive, got {distance!r}")
    return along_row_pose(row, pose, distance)


def back_step_pose(row: RowLine, pose: Pose2D, distance: float) -> Pose2D:
    """The pose ``distance`` metres back up the row from ``pose``, still facing down the row."""
    if not distance > 0:
        raise ValueError(f"the back-step distance must be positive, got {distance!r}")
    return along_row_pose(row, pose, -distance)


def turn_around_pose(pose: Pose2D, advance: float = 0.0) -> Pose2D:
    """``pose`` moved ``advance`` metres ahead and turned to face the other way.

    The heading is the old one plus pi (wrapped). Stepping ahead before the turn puts
    the last vines of the other line inside a forward camera's view on the way back.
    """
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return Pose2D(pose.x + advance * c, pose.y + advance * s, wrap_angle(pose.yaw + math.pi))
