"""One entry point for the row fit: pick the method, or update a row already known.

``fit_row`` is what the ``FitRow`` leaf calls. Without a previous row it runs the
initial fit by the chosen method:

* ``"determinant"`` - the paper's eq. 2 and A/B/C rule
  (:func:`~vinum_bt.geometry.row_determinant.determinant_row`); one line;
* ``"ransac"`` - RANSAC + total least squares
  (:func:`~vinum_bt.geometry.row_ransac.ransac_rows`); up to both sides of the row
  and their centre line.

The working line (the one whose vines the robot visits) is the determinant line, or
the RANSAC line nearest the robot. Two RANSAC lines are the row's two sides only with
an alley of ``min_alley`` between them, where the robot can stand to work either;
closer together, one of them is clutter, and only the one holding more trunks (of
those ``side`` and the prior allow; on a tie the one nearer the prior's heading) is
kept: a line of three stakes a metre beside a row of four, nearer the
robot than the row, is not worked as the row. ``side`` narrows the initial choice to the lines
on the robot's ``left`` or ``right`` (seen along its heading): a robot that works
both sides of a row, arm on its left, walks down with one line on its left, turns
at the row's end and walks back with the other line on its left.

With a previous row the vector is *updated*, as the paper does while the robot walks:
the trunks within ``band`` metres of the previous working line are refitted by total
least squares, keeping the previous direction of travel (with RANSAC, trunks further
than ``ransac_threshold`` from the refitted line are then dropped and the line refitted,
twice, so a stake just inside the band does not tilt the row), so newly confirmed trunks
refine the line and trunks of the neighbouring row (further than ``band``) never
capture it. With RANSAC, the opposite side is searched again among the trunks
outside the band. If fewer than ``min_points`` trunks lie in the band the previous
line is kept.

A :class:`RowPrior` is what the mission knows of the layout: the row's approximate
heading (by default the robot's direction of travel) with a tolerance, and the vine
spacing when known. A line further off the heading is never the row (RANSAC searches
only along it; a determinant line off it is rejected; an update off it keeps the
previous line), and with a spacing, a line whose trunks do not keep it (less than half
their gaps a whole number of spacings: a line of stakes beside the row) is not chosen.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vinum_bt.geometry.linefit import along, orient, perpendicular_distances, side_of, tls_line
from vinum_bt.geometry.row_determinant import determinant_row
from vinum_bt.geometry.row_gaps import spacing_agreement
from vinum_bt.geometry.row_ransac import centre_line, is_other_side, ransac_rows
from vinum_bt.types import ARM_SIDES, Pose2D, RowLine, VineTrack

__all__ = ["RowFit", "RowPrior", "fit_row", "heading_gap", "ROW_METHODS", "ROW_SIDES"]

ROW_METHODS = ("determinant", "ransac")
ROW_SIDES = ("nearest", *ARM_SIDES)


@dataclass(frozen=True)
class RowFit:
    """A row fit: the working line, every side found, and the centre line when both sides are."""

    working: RowLine
    lines: tuple[RowLine, ...]
    centre: RowLine | None = None

    @property
    def heading(self) -> float:
        """The direction of travel as a yaw (the centre line's when known)."""
        return (self.centre or self.working).heading


@dataclass(frozen=True)
class RowPrior:
    """Layout knowledge: the row's heading (map yaw) within ``max_angle`` radians, the vine spacing (0: unknown)."""

    heading: float
    max_angle: float = 0.6
    spacing: float = 0.0
    min_agreement: float = 0.5

    def accepts(self, line: RowLine, pts: np.ndarray, ids: Sequence[int]) -> bool:
        """True when ``line`` keeps the heading and (when known) the spacing."""
        if heading_gap(line, self.heading) > self.max_angle:
            return False
        if self.spacing <= 0:
            return True
        where = {i: k for k, i in enumerate(ids)}
        trunks = [tuple(pts[where[i]]) for i in line.inlier_ids if i in where]
        return spacing_agreement(trunks, line, self.spacing) >= self.min_agreement


def heading_gap(line: RowLine, heading: float) -> float:
    """The angle (radians, 0 to pi/2) between the line, either way along it, and ``heading``."""
    cos = abs(line.direction[0] * math.cos(heading) + line.direction[1] * math.sin(heading))
    return math.acos(min(1.0, cos))


def _alley(a: RowLine, b: RowLine, pts: np.ndarray, ids: Sequence[int]) -> float:
    """The width (metres) between two lines: the least distance of either's trunks from the other line."""
    where = {i: k for k, i in enumerate(ids)}

    def least(trunks_of: RowLine, line: RowLine) -> float:
        trunks = pts[[where[i] for i in trunks_of.inlier_ids if i in where]]
        return float(perpendicular_distances(trunks, np.array(line.point), np.array(line.direction)).min()) if len(trunks) else math.inf

    return min(least(b, a), least(a, b))


def _stronger(lines: Sequence[RowLine], robot: Pose2D, prior: RowPrior | None) -> RowLine:
    """Of lines that cannot all be the row, the one holding the most trunks; on a tie the one along the prior's heading, else the nearest."""
    most = max(len(line.inlier_ids) for line in lines)
    best = [line for line in lines if len(line.inlier_ids) == most]
    if prior is not None:
        return min(best, key=lambda line: heading_gap(line, prior.heading))
    return _nearest_line(best, robot)


def _nearest_line(lines: Sequence[RowLine], robot: Pose2D) -> RowLine:
    here = np.array([[robot.x, robot.y]])
    return min(
        lines,
        key=lambda line: float(perpendicular_distances(here, np.array(line.point), np.array(line.direction))[0]),
    )


def _local(near: np.ndarray, pts: np.ndarray, p0: np.ndarray, d0: np.ndarray, robot: Pose2D, window: float, need: int) -> np.ndarray:
    """``near`` narrowed to the trunks within ``window`` m along the line (``p0``, ``d0``) of the robot (at least the ``need`` nearest)."""
    gap = np.abs(along(pts, p0, d0) - float(along(np.array([[robot.x, robot.y]]), p0, d0)[0]))
    idx = np.flatnonzero(near)
    keep = idx[gap[idx] <= window]
    if len(keep) < need:
        keep = idx[np.argsort(gap[idx], kind="stable")[:need]]
    local = np.zeros_like(near)
    local[keep] = True
    return local


def _nearest_line_of(pts: np.ndarray, near: np.ndarray, p0: np.ndarray, d0: np.ndarray, gap: float) -> np.ndarray:
    """Of the ``near`` trunks, those of the line parallel to (``p0``, ``d0``) that lies nearest it.

    The trunks' signed offsets from the line are split wherever two neighbours stand more
    than ``gap`` apart; the group whose median offset is smallest is kept. The line
    before need not pass through either group: the map it was fitted in has since
    followed the drift, and the row may now lie a little to one side of it.
    """
    idx = np.flatnonzero(near)
    normal = np.array([-d0[1], d0[0]])
    offsets = (pts[idx] - p0) @ normal
    order = np.argsort(offsets)
    groups = np.split(idx[order], np.flatnonzero(np.diff(offsets[order]) > gap) + 1)
    best = min(groups, key=lambda g: abs(float(np.median((pts[g] - p0) @ normal))))
    kept = np.zeros_like(near)
    kept[best] = True
    return kept


def _updated(pts: np.ndarray, ids: Sequence[int], previous: RowLine, robot: Pose2D, band: float, min_points: int, trim: float | None = None, window: float = 0.0) -> RowLine:
    p0, d0 = np.array(previous.point), np.array(previous.direction)
    near = perpendicular_distances(pts, p0, d0) <= band
    if int(near.sum()) < max(2, min_points):
        return previous
    if window > 0:
        near = _local(near, pts, p0, d0, robot, window, max(2, min_points))
    centroid, direction, residual = tls_line(pts[near])
    if trim is not None:
        for _ in range(2):  # robust: drop band trunks off the refitted line (a stake beside the row)
            kept = near & (perpendicular_distances(pts, centroid, direction) <= trim)
            if int(kept.sum()) < max(2, min_points):
                # the refit lies between two lines (the row and stakes beside it, both in the band): keep the nearer one
                kept = _nearest_line_of(pts, near, p0, d0, trim)
            if int(kept.sum()) < max(2, min_points):
                break
            near = kept
            centroid, direction, residual = tls_line(pts[near])
    direction = orient(direction, d0)
    idx = np.flatnonzero(near)
    s = along(pts[idx], centroid, direction)
    first = centroid + direction * float(s.min())
    return RowLine(
        point=(float(first[0]), float(first[1])),
        direction=(float(direction[0]), float(direction[1])),
        side=side_of((robot.x, robot.y), first, direction),
        inlier_ids=tuple(int(ids[k]) for k in idx[np.argsort(s)]),
        residual=residual,
        method=previous.method,
    )


def fit_row(
    tracks: Sequence[VineTrack],
    robot: Pose2D,
    *,
    method: str = "determinant",
    epsilon: float = 0.1,
    min_points: int = 3,
    ransac_threshold: float = 0.15,
    ransac_iterations: int = 200,
    seed: int = 0,
    previous: RowLine | None = None,
    band: float = 0.4,
    side: str = "nearest",
    prior: RowPrior | None = None,
    window: float = 0.0,
    min_alley: float = 0.0,
) -> RowFit | None:
    """Fit (or update) the row through the confirmed ``tracks``; None when no line can be found.

    ``side`` (initial fit only): the working line is the nearest line, or the nearest
    on the robot's ``left`` / ``right``; None when no line lies on that side.
    ``prior``: only lines it accepts (:class:`RowPrior`); None when none is.
    ``window`` (updates only): when positive, only the band's trunks within this many
    metres along the row of the robot (at least the ``min_points`` nearest) refine the
    line, so the working line follows a curved row as a local tangent instead of its chord.
    ``min_alley`` (RANSAC): two lines nearer than this (metres) to each other are not the
    row's two sides; of those ``side`` and ``prior`` allow, only the one holding more
    trunks is kept (on a tie the one nearer the prior's heading, without a prior the nearer).
    """
    if method not in ROW_METHODS:
        raise ValueError(f"unknown row-fit method {method!r}; use one of {', '.join(ROW_METHODS)}")
    if side not in ROW_SIDES:
        raise ValueError(f"unknown row side {side!r}; use one of {', '.join(ROW_SIDES)}")
    pts = np.array([[t.x, t.y] for t in tracks], dtype=float).reshape(-1, 2)
    ids = [t.id for t in tracks]
    if previous is not None:
        working = _updated(pts, ids, previous, robot, band, min_points, ransac_threshold if method == "ransac" else None, window)
        if prior is not None and heading_gap(working, prior.heading) > prior.max_angle:
            working = previous
        lines: list[RowLine] = [working]
        if method == "ransac":
            outside = np.flatnonzero(~np.isin(ids, working.inlier_ids))
            others = ransac_rows(pts[outside], [ids[k] for k in outside], robot, ransac_threshold, ransac_iterations, min_points, seed)
            lines += [o for o in others if is_other_side(working, o, ransac_threshold) and _alley(working, o, pts, ids) >= min_alley][:1]
    elif method == "determinant":
        line = determinant_row(pts, ids, (robot.x, robot.y), epsilon, min_points)
        if line is None or side not in ("nearest", line.side) or (prior is not None and not prior.accepts(line, pts, ids)):
            return None
        working, lines = line, [line]
    else:
        axis = None if prior is None else np.array([math.cos(prior.heading), math.sin(prior.heading)])
        limit = math.pi / 2 if prior is None else prior.max_angle
        lines = ransac_rows(pts, ids, robot, ransac_threshold, ransac_iterations, min_points, seed, axis=axis, max_axis_angle=limit)
        eligible = [line for line in lines if side in ("nearest", line.side) and (prior is None or prior.accepts(line, pts, ids))]
        if not eligible:
            return None
        if len(lines) == 2 and _alley(lines[0], lines[1], pts, ids) < min_alley:  # no alley between them: one is clutter
            working = _stronger(eligible, robot, prior)
            lines = [working]
        else:
            working = _nearest_line(eligible, robot)
    centre = centre_line(lines[0], lines[1]) if len(lines) == 2 else None
    return RowFit(working=working, lines=tuple(lines), centre=centre)
