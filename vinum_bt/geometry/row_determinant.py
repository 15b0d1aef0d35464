"""The paper's row line: the determinant test (eq. 2) and the A/B/C rule.

Three poses are collinear when the determinant of the two vectors from the first to
the others is zero. The paper accepts a trunk on a line when::

    | det [[X_i, X_j], [Y_i, Y_j]] | <= epsilon                        (eq. 2)

We take ``(X_i, Y_i)`` as the vector from the line's **first point** to the point that
defines the line, and ``(X_j, Y_j)`` as the vector from that same first point to the
trunk being tested. The determinant is then the length of the defining vector times
the trunk's perpendicular distance from the line, so ``epsilon`` is in square metres
and a line defined by nearer neighbours is more lenient than one defined by far ones;
that is the paper's own scaling and we keep it.

The initial vector follows the paper's rule. With ``gp`` the trunk closest to the
robot:

* ``A`` - the candidate lines that hold ``gp``;
* ``B`` - those of ``A`` where ``gp`` is the first pose (every other trunk on the line
  lies ahead of it, a non-negative coordinate along the line);
* ``C`` - the line of ``B`` with the shortest distance from ``gp`` to the next trunk on
  it: within a row trunks are a vine spacing apart, across rows an alley apart, so
  the row line is the shortest (the paper's stated assumption). Ties go to the line
  holding more trunks.

A line of ``A`` on which ``gp`` is the first pose is, up to the tolerance, a line
through ``gp`` and one other trunk, so ``B`` is built directly from the pairs
``(gp, p_j)`` in O(N^2) vectorised work instead of enumerating every pair of trunks.
Candidate lines must hold at least ``min_points`` trunks. The returned direction is
the total-least-squares fit (:func:`~vinum_bt.geometry.linefit.tls_line`) through
the trunks of ``C``, pointing from ``gp`` towards the others: the way down the row.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vinum_bt.geometry.linefit import along, orient, side_of, tls_line
from vinum_bt.types import RowLine

__all__ = ["determinant_row"]


def determinant_row(
    points: np.ndarray,
    ids: Sequence[int],
    robot_xy: tuple[float, float],
    epsilon: float,
    min_points: int = 3,
) -> RowLine | None:
    """The row line by eq. 2 and the A/B/C rule, or None when no line holds ``min_points`` trunks.

    ``points`` is N x 2 (confirmed trunk positions), ``ids`` their vine ids.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if n < max(2, min_points):
        return None
    g = int(np.argmin(np.hypot(pts[:, 0] - robot_xy[0], pts[:, 1] - robot_xy[1])))
    rel = pts - pts[g]  # vectors from the first point gp
    others = np.array([j for j in range(n) if j != g])
    v = rel[others]  # one defining vector per candidate line (gp, p_j)
    det = v[:, 0:1] * rel[None, :, 1] - v[:, 1:2] * rel[None, :, 0]  # (lines, points)
    members = np.abs(det) <= epsilon
    members[:, g] = True
    members[np.arange(len(others)), others] = True
    t = v @ rel.T  # along-line coordinate (scaled by |v|) of every point
    gp_first = np.all(np.where(members, t >= -1e-12, True), axis=1)
    counts = members.sum(axis=1)
    dist = np.hypot(rel[:, 0], rel[:, 1])
    step = np.where(members, dist[None, :], np.inf)
    step[:, g] = np.inf
    nearest_step = step.min(axis=1)
    in_b = gp_first & (counts >= min_points)
    if not np.any(in_b):
        return None
    candidates = np.flatnonzero(in_b)
    best = min(candidates, key=lambda c: (nearest_step[c], -counts[c], others[c]))
    chosen = np.flatnonzero(members[best])
    centroid, direction, residual = tls_line(pts[chosen])
    direction = orient(direction, v[best])
    first = centroid + direction * float(along(pts[g : g + 1], centroid, direction)[0])
    order = chosen[np.argsort(along(pts[chosen], first, direction))]
    return RowLine(
        point=(float(first[0]), float(first[1])),
        direction=(float(direction[0]), float(direction[1])),
        side=side_of(robot_xy, first, direction),
        inlier_ids=tuple(int(ids[i]) for i in order),
        residual=residual,
        method="determinant",
    )
