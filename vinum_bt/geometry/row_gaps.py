"""The row's spacing: how regular a line's trunks are, and where vines should be but none was found.

:func:`spacing_agreement` says how well a candidate row line's trunks keep a known
spacing (the share of consecutive gaps that are a whole number of spacings), so a line
of clutter parallel to the row, at another spacing or none, does not pass for the row.

Vines stand at a regular spacing along the row. :func:`suspected_missing` takes the
vines the mission handled (their positions), projects them on the row line and
returns the expected positions of the vines that should stand in every gap longer
than ``factor`` spacings, and -- when the row's vine count is known -- after the last
vine found, up to that count (:func:`past_the_end`, which also gives the one place a
next vine would stand when the count is not known: the mission's end look). The spacing is the prior when given, else the median
gap between consecutive vines (needs three vines).

A row that bends away from a straight working line leaves its last vines beside that
line: :func:`continuing_the_row` finds the points past the last vine handled that lie
on the curve (a parabola in the row's frame) through the vines handled, so a row is
not declared complete while the confirmed vines its curve leads to were never visited.

Vines stand a spacing apart, so two vines handled nearer each other along the row than
a third of it are not both vines: :func:`crowded` names such pairs (a stake or a post
approached as the next vine beside a true one), and the row is not complete.

Before such a vine is given up, the mission looks at the gap again:
:func:`gap_view_pose` is the pose from which the camera sees the expected position --
short of where the arm would stand beside that vine, by the least distance at which
the camera still has it in view (:func:`~vinum_bt.geometry.arrival.view_standoff`);
the look's relaxed detections count only where :func:`trunk_at` finds them one tight
cluster at the expected position.
Pure numpy, no robot.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vinum_bt.geometry.approach import approach_pose
from vinum_bt.geometry.arrival import view_standoff
from vinum_bt.geometry.linefit import along, perpendicular_distances
from vinum_bt.geometry.viewing import staging_pose
from vinum_bt.types import Pose2D, RowLine, RowSide

__all__ = [
    "row_spacing",
    "spacing_agreement",
    "gap_agreement",
    "suspected_missing",
    "past_the_end",
    "trunk_at",
    "distance_from_row",
    "beside_a_vine",
    "continuing_the_row",
    "crowded",
    "gap_view_pose",
]


def spacing_agreement(positions: Sequence[tuple[float, float]], row: RowLine, spacing: float, tolerance: float = 0.25) -> float:
    """Share (0-1) of consecutive gaps along ``row`` within ``tolerance`` spacings of a whole, non-zero number of spacings."""
    if spacing <= 0:
        raise ValueError("the spacing must be positive")
    if len(positions) < 2:
        return 1.0
    s = np.sort(along(np.asarray(positions, float).reshape(-1, 2), np.array(row.point), np.array(row.direction)))
    return gap_agreement(np.diff(s), spacing, tolerance)


def gap_agreement(gaps: np.ndarray, spacing: float, tolerance: float = 0.25) -> float:
    """Share (0-1) of ``gaps`` (metres, at least one) within ``tolerance`` spacings of a whole, non-zero number of ``spacing``."""
    ratio = np.asarray(gaps, float) / spacing
    whole = np.round(ratio)
    return float(np.mean((whole >= 1) & (np.abs(ratio - whole) <= tolerance)))


def distance_from_row(found: Sequence[tuple[float, float]], points: Sequence[tuple[float, float]], row: RowLine) -> np.ndarray:
    """Each point's distance (m) from the row: from the polyline through the ``found`` vines where it lies along their span, else from ``row``'s line.

    A working line fitted locally (a curved row's tangent at its end) strays from the
    row's first vines; the vines handled say where the row really ran.
    """
    q = np.asarray(points, float).reshape(-1, 2)
    p0, d = np.array(row.point, float), np.array(row.direction, float)
    result = perpendicular_distances(q, p0, d) if len(q) else np.zeros(0)
    if len(found) < 2 or not len(q):
        return result
    f = np.asarray(found, float).reshape(-1, 2)
    f = f[np.argsort(along(f, p0, d), kind="stable")]
    s_found, s_query = along(f, p0, d), along(q, p0, d)
    inside = (s_query >= s_found[0]) & (s_query <= s_found[-1])
    a, b = f[:-1], f[1:]
    ab = b - a
    for k in np.flatnonzero(inside):
        t = np.clip(np.einsum("ij,ij->i", q[k] - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12), 0.0, 1.0)
        result[k] = float(np.min(np.hypot(*(a + t[:, None] * ab - q[k]).T)))
    return result


def beside_a_vine(found: Sequence[tuple[float, float]], points: Sequence[tuple[float, float]], row: RowLine, reach: float) -> np.ndarray:
    """Whether each point stands level with one of the ``found`` vines: less than ``reach`` m from it along ``row``.

    Vines stand a spacing apart along the row, so a trunk level with a vine handled
    (a stake beside it, or the same trunk seen from afar) is not a vine of its own.
    """
    q = np.asarray(points, float).reshape(-1, 2)
    if not len(found) or not len(q):
        return np.zeros(len(q), dtype=bool)
    p0, d = np.array(row.point, float), np.array(row.direction, float)
    s_found = along(np.asarray(found, float).reshape(-1, 2), p0, d)
    return np.asarray(np.abs(along(q, p0, d)[:, None] - s_found[None, :]).min(axis=1) < reach)


def continuing_the_row(found: Sequence[tuple[float, float]], points: Sequence[tuple[float, float]], row: RowLine, tolerance: float, reach: float) -> list[int]:
    """Indices of ``points`` that continue the row past the last of the ``found`` vines.

    The found vines' lateral offsets from ``row`` are fitted against their along-row
    coordinates (a parabola with four or more vines spanning 2 m, else a line; nothing
    with fewer than three vines); walking on past the last one, a point within
    ``tolerance`` metres of that curve and within ``reach`` metres of the previous vine
    along the row continues it.
    """
    if len(found) < 3 or not points:
        return []
    p0, d = np.array(row.point, float), np.array(row.direction, float)
    normal = np.array([-d[1], d[0]])
    f = np.asarray(found, float).reshape(-1, 2) - p0
    s, lateral = f @ d, f @ normal
    coef = np.polyfit(s, lateral, 2 if len(s) >= 4 and float(np.ptp(s)) >= 2.0 else 1)
    q = np.asarray(points, float).reshape(-1, 2) - p0
    qs, ql = q @ d, q @ normal
    end, taken = float(s.max()), []
    for k in np.argsort(qs, kind="stable"):
        if qs[k] <= end:
            continue
        if qs[k] - end > reach:
            break
        if abs(ql[k] - float(np.polyval(coef, qs[k]))) <= tolerance:
            taken.append(int(k))
            end = float(qs[k])
    return taken


def crowded(positions: Sequence[tuple[float, float]], row: RowLine, spacing: float = 0.0, fraction: float = 0.33) -> list[tuple[int, int]]:
    """Index pairs of ``positions`` consecutive along ``row`` and nearer each other along it than ``fraction`` of the spacing.

    The spacing is ``spacing`` when positive (a prior), else the median gap between
    consecutive positions (needs three): one short gap among regular ones does not move
    it, where :func:`row_spacing` would take it for the unit of a row that lost vines
    once it is a third of the gaps. Across the row the two may stand any distance
    apart: a stake beside the row level with a vine is no vine of its own either.
    """
    if len(positions) < 2 or fraction <= 0:
        return []
    pts = np.asarray(positions, float).reshape(-1, 2)
    s = along(pts, np.array(row.point, float), np.array(row.direction, float))
    order = np.argsort(s)
    gaps = np.diff(s[order])
    step = spacing if spacing > 0 else (float(np.median(gaps)) if gaps.size >= 2 else 0.0)
    if step <= 0:
        return []
    return [(int(order[k]), int(order[k + 1])) for k in np.flatnonzero(gaps < fraction * step)]


def row_spacing(positions: Sequence[tuple[float, float]], row: RowLine) -> float | None:
    """The vine spacing (m) the gaps between consecutive vines along ``row`` show; None with fewer than three vines.

    The median of the gaps of about one spacing (up to 1.5 times the shortest) when they
    are at least a third of all gaps, else the median gap: a row that lost every other
    vine (gaps 0.8, 1.6, 1.6 m) has a spacing of 0.8 m, not the median 1.6 m, while one
    short gap among regular ones (a trunk seen twice) does not halve it.
    """
    if len(positions) < 3:
        return None
    s = np.sort(along(np.asarray(positions, float).reshape(-1, 2), np.array(row.point), np.array(row.direction)))
    gaps = np.diff(s)
    gaps = gaps[gaps > 1e-6]
    if not gaps.size:
        return None
    unit = gaps[gaps <= 1.5 * gaps.min()]
    return float(np.median(unit if 3 * unit.size >= gaps.size else gaps))


def suspected_missing(
    positions: Sequence[tuple[float, float]],
    row: RowLine,
    *,
    spacing: float = 0.0,
    factor: float = 1.5,
    expected_vines: int = 0,
) -> list[tuple[float, float]]:
    """Expected positions of vines missing between (and, with ``expected_vines``, after) ``positions``.

    ``spacing`` > 0 is the known vine spacing, else it is estimated from the positions;
    with no spacing known nothing is suspected. A gap longer than ``factor`` spacings
    holds ``round(gap / spacing) - 1`` missing vines, evenly spread.
    """
    if factor <= 1.0:
        raise ValueError("the gap factor must be above 1")
    frame = _along_the_row(positions, row, spacing)
    if frame is None:
        return []
    step, p0, d, normal, pts, s = frame
    offsets = (pts - p0) @ normal  # keep each gap's missing vines on the line through its neighbours
    missing: list[tuple[float, float]] = []
    for k in range(len(s) - 1):
        gap = s[k + 1] - s[k]
        if gap <= factor * step:
            continue
        n = max(1, round(gap / step) - 1)
        for j in range(1, n + 1):
            f = j / (n + 1)
            at = s[k] + f * gap
            off = offsets[k] + f * (offsets[k + 1] - offsets[k])
            missing.append(_point(p0, d, normal, at, off))
    return missing + past_the_end(positions, row, spacing=step, count=expected_vines - len(s) - len(missing))


def past_the_end(positions: Sequence[tuple[float, float]], row: RowLine, *, spacing: float = 0.0, count: int = 1) -> list[tuple[float, float]]:
    """Where ``count`` more vines would stand past the last of ``positions`` along ``row``, a spacing apart.

    On the line parallel to ``row`` through the last vine; ``spacing`` as in
    :func:`suspected_missing` (the prior, else estimated); [] with no spacing known or
    ``count`` below 1.
    """
    frame = _along_the_row(positions, row, spacing) if count >= 1 else None
    if frame is None:
        return []
    step, p0, d, normal, pts, s = frame
    at, offset = float(s[-1]), float((pts[-1] - p0) @ normal)
    return [_point(p0, d, normal, at + j * step, offset) for j in range(1, count + 1)]


def trunk_at(points: Sequence[tuple[float, float]], expected: tuple[float, float], radius: float, max_spread: float, min_points: int) -> list[int]:
    """The indices of ``points`` that make one trunk at ``expected``, or [] when they do not.

    The points within ``radius`` of ``expected`` (a re-look's detections, every frame
    together) are one trunk when there are at least ``min_points`` of them and they
    stand within ``max_spread`` (RMS, metres) of their mean: a trunk seen from one place
    holds still to a centimetre or two, while what relaxed thresholds pick out of fog or
    shadow wanders by a decimetre from frame to frame.
    """
    if not points:
        return []
    pts = np.asarray(points, float).reshape(-1, 2)
    near = np.flatnonzero(np.hypot(*(pts - np.asarray(expected, float)).T) <= radius)
    if near.size < max(1, min_points):
        return []
    members = pts[near]
    spread = float(np.sqrt(np.mean(np.sum((members - members.mean(axis=0)) ** 2, axis=1))))
    return [int(i) for i in near] if spread <= max_spread else []


def _along_the_row(positions: Sequence[tuple[float, float]], row: RowLine, spacing: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The spacing (``spacing`` when positive, else estimated), the row's point, direction and normal, and ``positions`` sorted along it with how far along each stands; None with no positions or no spacing known."""
    if not positions:
        return None
    step = spacing if spacing > 0 else row_spacing(positions, row)
    if step is None or step <= 0:
        return None
    p0, d = np.array(row.point, float), np.array(row.direction, float)
    pts = np.asarray(positions, float).reshape(-1, 2)
    s = along(pts, p0, d)
    order = np.argsort(s)
    return step, p0, d, np.array([-d[1], d[0]]), pts[order], s[order]


def _point(p0: np.ndarray, d: np.ndarray, normal: np.ndarray, at: float, offset: float) -> tuple[float, float]:
    xy = p0 + d * at + normal * offset
    return (float(xy[0]), float(xy[1]))


def gap_view_pose(
    expected: tuple[float, float],
    row: RowLine,
    robot_xy: tuple[float, float],
    offset_d: float,
    arm_mount: tuple[float, float],
    arm_side: RowSide,
    camera_xy: tuple[float, float],
    camera_yaw: float,
    half_fov: float,
    min_range: float,
) -> Pose2D | None:
    """The base pose, on the robot's side of ``row`` and facing along it, from which the camera sees ``expected``.

    It stands on the approach line of a vine at ``expected`` (offset ``offset_d``, the
    arm on ``arm_side``), short of that approach goal by the least distance at which the
    camera (at ``camera_xy`` in the base frame, looking ``camera_yaw`` off the heading)
    has ``expected`` within ``half_fov`` and at least ``min_range`` away; None when no
    such pose is found within 3 m.
    """
    goal = approach_pose(-1, expected, row, robot_xy, offset_d, arm_mount, arm_side).goal
    back = view_standoff(goal, expected, camera_xy, camera_yaw, half_fov, min_range)
    return None if back is None else staging_pose(goal, back)
