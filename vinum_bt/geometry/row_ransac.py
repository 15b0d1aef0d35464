"""The robust row fit: RANSAC, then total least squares on the inliers, for both sides.

The determinant rule trusts every confirmed trunk; a false positive that survived the
filter can capture the initial line. RANSAC (random sample consensus) instead draws
pairs of trunks, finds the trunks within ``threshold`` metres of the line through each
pair, keeps the pair with the most *close, regularly spaced* support (each inlier
counted as ``1 - (d / threshold)**2`` for its distance ``d`` off the line, as MSAC
does: a row's trunks stand within a few centimetres of it, a line of clutter that
passes two vines a decimetre off does not; times the share of the inliers' gaps along
the line that are a whole number of their smallest gap, within a quarter: a row's
vines stand a spacing apart, clutter does not; ties: the smallest summed distance),
and refits that consensus set by total least squares, twice, re-selecting the inliers
of the refined line in between. Outliers far from the row cannot move the result.

Both sides of the row: the first line's inliers are removed and RANSAC runs again. The
second line is accepted only if it is nearly parallel to the first (within
``max_angle_deg``), at least two thresholds away from it, and holds at least
``max(min_points, half the first line's)`` trunks, so a few collinear false positives
do not make a phantom row. The centre line runs midway between the two along their
mean direction: the heading of the alley the robot walks.

Orientation: every direction points the way the robot faces (non-negative dot product
with its heading), and each line's ``point`` is the foot of its first trunk along that
direction. Sides are seen from the robot: ``left`` when the line is to its left.
A layout prior narrows the search: with ``axis`` (a unit direction, the row's expected
heading) and ``max_angle`` only hypotheses within ``max_angle`` radians of the axis are
drawn and a refined line further off is refused, so a line of clutter across the row,
however well supported, is never the row: the search goes on among the lines along it.
Sampling uses ``numpy.random.default_rng(seed)`` and is vectorised (all hypotheses
scored in one matrix product), so a fit is deterministic for a seed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vinum_bt.geometry.linefit import along, orient, perpendicular_distances, side_of, tls_line
from vinum_bt.geometry.row_gaps import gap_agreement
from vinum_bt.types import Pose2D, RowLine, RowSide

__all__ = ["ransac_inliers", "ransac_rows", "is_other_side", "centre_line", "regularity", "REGULARITY_TOLERANCE"]


def ransac_inliers(
    points: np.ndarray,
    threshold: float,
    iterations: int,
    rng: np.random.Generator,
    min_points: int = 2,
    axis: np.ndarray | None = None,
    max_angle: float = math.pi / 2,
) -> np.ndarray | None:
    """Boolean inlier mask of the best line through ``points`` (N x 2), or None if fewer than ``min_points``.

    With ``axis``, only lines within ``max_angle`` radians of it count.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < max(2, min_points):
        return None
    i = rng.integers(0, n, size=iterations)
    j = (i + rng.integers(1, n, size=iterations)) % n  # j != i
    v = pts[j] - pts[i]
    norms = np.hypot(v[:, 0], v[:, 1])
    ok = norms > 1e-9
    i, v = i[ok], v[ok] / norms[ok, None]
    cos_max = math.cos(max_angle)
    if axis is not None:
        along_axis = np.abs(v @ np.asarray(axis, float)) >= cos_max
        i, v = i[along_axis], v[along_axis]
    if len(i) == 0:
        return None
    # |cross(v, p - p_i)| for every hypothesis and point, as one matrix product
    normal = np.stack([-v[:, 1], v[:, 0]], axis=1)
    offset = np.einsum("hk,hk->h", normal, pts[i])
    dist = np.abs(normal @ pts.T - offset[:, None])  # (hypotheses, points)
    inside = dist <= threshold
    counts = inside.sum(axis=1)
    cost = np.where(inside, dist, threshold).sum(axis=1)
    along_line = pts @ v.T  # (points, hypotheses): each point's position along each hypothesis
    closeness = np.where(inside, 1.0 - (dist / threshold) ** 2, 0.0).sum(axis=1)  # each inlier counts less the farther it stands off the line
    support = np.array([closeness[h] * regularity(along_line[inside[h], h]) if counts[h] >= max(2, min_points) else 0.0 for h in range(len(i))])
    best = int(np.lexsort((cost, -support))[0])
    mask = inside[best]
    for _ in range(2):  # refine: TLS on the consensus set, re-select inliers
        if mask.sum() < 2:
            break
        centroid, direction, _ = tls_line(pts[mask])
        if axis is not None and abs(float(direction @ np.asarray(axis, float))) < cos_max:
            return None
        mask = perpendicular_distances(pts, centroid, direction) <= threshold
    if mask.sum() < max(2, min_points):
        return None
    return mask


REGULARITY_TOLERANCE = 0.25
"""A gap agrees when it is within this many units of a whole number of the smallest gap."""


def regularity(positions: np.ndarray, tolerance: float = REGULARITY_TOLERANCE) -> float:
    """Share (0-1) of the gaps between ``positions`` (along a line) that are a whole number of the smallest gap.

    Vines stand a spacing apart (a missing one leaves twice the gap), so a row scores 1;
    two vines and a few stakes that happen to line up score low. Fewer than two gaps score 1.
    """
    gaps = np.diff(np.sort(np.asarray(positions, float)))
    gaps = gaps[gaps > 1e-6]
    if len(gaps) < 2:
        return 1.0
    return gap_agreement(gaps, float(gaps.min()), tolerance)


def _line(pts: np.ndarray, ids: Sequence[int], mask: np.ndarray, robot: Pose2D) -> RowLine:
    centroid, direction, residual = tls_line(pts[mask])
    direction = orient(direction, np.array([math.cos(robot.yaw), math.sin(robot.yaw)]))
    idx = np.flatnonzero(mask)
    s = along(pts[idx], centroid, direction)
    order = idx[np.argsort(s)]
    first = centroid + direction * float(s.min())
    return RowLine(
        point=(float(first[0]), float(first[1])),
        direction=(float(direction[0]), float(direction[1])),
        side=side_of((robot.x, robot.y), first, direction),
        inlier_ids=tuple(int(ids[k]) for k in order),
        residual=residual,
        method="ransac",
    )


def ransac_rows(
    points: np.ndarray,
    ids: Sequence[int],
    robot: Pose2D,
    threshold: float,
    iterations: int = 200,
    min_points: int = 3,
    seed: int = 0,
    max_angle_deg: float = 20.0,
    axis: np.ndarray | None = None,
    max_axis_angle: float = math.pi / 2,
) -> list[RowLine]:
    """Up to two row lines (the sides of the row) in order of support; [] when none holds ``min_points``.

    ``axis`` / ``max_axis_angle``: only lines within that angle (radians) of the axis.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    rng = np.random.default_rng(seed)
    first_mask = ransac_inliers(pts, threshold, iterations, rng, min_points, axis, max_axis_angle)
    if first_mask is None:
        return []
    lines = [_line(pts, ids, first_mask, robot)]
    rest = np.flatnonzero(~first_mask)
    need = max(min_points, math.ceil(0.5 * int(first_mask.sum())))
    second = ransac_inliers(pts[rest], threshold, iterations, rng, need, axis, max_axis_angle)
    if second is not None:
        mask = np.zeros(len(pts), dtype=bool)
        mask[rest[second]] = True
        candidate = _line(pts, ids, mask, robot)
        if is_other_side(lines[0], candidate, threshold, max_angle_deg):
            lines.append(candidate)
    return lines


def is_other_side(line: RowLine, candidate: RowLine, threshold: float, max_angle_deg: float = 20.0) -> bool:
    """True when ``candidate`` can be the row's other side: nearly parallel and clearly apart."""
    d1, d2 = np.array(line.direction), np.array(candidate.direction)
    angle = math.degrees(math.acos(min(1.0, abs(float(d1 @ d2)))))
    gap = float(perpendicular_distances(np.array([candidate.point]), np.array(line.point), d1)[0])
    return angle <= max_angle_deg and gap > 2.0 * threshold


def centre_line(a: RowLine, b: RowLine) -> RowLine:
    """The line midway between two row sides, along their mean direction (side ``"centre"``)."""
    da = np.array(a.direction)
    db = orient(np.array(b.direction), da)
    direction = (da + db) / np.linalg.norm(da + db)
    pa = np.array(a.point)
    foot = np.array(b.point) + db * float(along(pa[None, :], np.array(b.point), db)[0])
    mid = 0.5 * (pa + foot)
    return RowLine(
        point=(float(mid[0]), float(mid[1])),
        direction=(float(direction[0]), float(direction[1])),
        side=RowSide.CENTRE,
        inlier_ids=(),
        residual=0.0,
        method=a.method,
    )
