"""One entry point for the row fit: pick the method, or update a row already known.

``fit_row`` is what the ``FitRow`` leaf calls. Without a previous row it runs the
initial fit by the chosen method:

* ``"determinant"`` - the paper's eq. 2 and A/B/C rule
  (:func:`~vinum_bt.geometry.row_determinant.determinant_row`); one line;
* ``"ransac"`` - RANSAC + total least squares
  (:func:`~vinum_bt.geometry.row_ransac.ransac_rows`); up to both sides of the row
  and their centre line.

The working line (the one whose vines the robot visits) is the determinant line, or
the RANSAC line nearest the robot. ``side`` narrows the initial choice to the lines
on the robot's ``left`` or ``right`` (seen along its heading): a robot that works
both sides of a row, arm on its left, walks down with one line on its left, turns
at the row's end and walks back with the other line on its left.

With a previous row the vector is *updated*, as the paper does while the robot walks:
the trunks within ``band`` metres of the previous working line are refitted by total
least squares, keeping the previous direction of travel, so newly confirmed trunks
refine the line and trunks of the neighbouring row (further than ``band``) never
capture it. With RANSAC, the opposite side is searched again among the trunks
outside the band. If fewer than ``min_points`` trunks lie in the band the previous
line is kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vinum_bt.geometry.linefit import along, orient, perpendicular_distances, side_of, tls_line
from vinum_bt.geometry.row_determinant import determinant_row
from vinum_bt.geometry.row_ransac import centre_line, is_other_side, ransac_rows
from vinum_bt.types import Pose2D, RowLine, VineTrack

__all__ = ["RowFit", "fit_row", "ROW_METHODS", "ROW_SIDES"]

ROW_METHODS = ("determinant", "ransac")
ROW_SIDES = ("nearest", "left", "right")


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


def _nearest_line(lines: Sequence[RowLine], robot: Pose2D) -> RowLine:
    here = np.array([[robot.x, robot.y]])
    return min(
        lines,
        key=lambda line: float(perpendicular_distances(here, np.array(line.point), np.array(line.direction))[0]),
    )


def _updated(pts: np.ndarray, ids: Sequence[int], previous: RowLine, robot: Pose2D, band: float, min_points: int) -> RowLine:
    p0, d0 = np.array(previous.point), np.array(previous.direction)
    near = perpendicular_distances(pts, p0, d0) <= band
    if int(near.sum()) < max(2, min_points):
        return previous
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
) -> RowFit | None:
    """Fit (or update) the row through the confirmed ``tracks``; None when no line can be found.

    ``side`` (initial fit only): the working line is the nearest line, or the nearest
    on the robot's ``left`` / ``right``; None when no line lies on that side.
    """
    if method not in ROW_METHODS:
        raise ValueError(f"unknown row-fit method {method!r}; use one of {', '.join(ROW_METHODS)}")
    if side not in ROW_SIDES:
        raise ValueError(f"unknown row side {side!r}; use one of {', '.join(ROW_SIDES)}")
    pts = np.array([[t.x, t.y] for t in tracks], dtype=float).reshape(-1, 2)
    ids = [t.id for t in tracks]
    if previous is not None:
        working = _updated(pts, ids, previous, robot, band, min_points)
        lines: list[RowLine] = [working]
        if method == "ransac":
            outside = np.flatnonzero(~np.isin(ids, working.inlier_ids))
            others = ransac_rows(pts[outside], [ids[k] for k in outside], robot, ransac_threshold, ransac_iterations, min_points, seed)
            lines += [o for o in others if is_other_side(working, o, ransac_threshold)][:1]
    elif method == "determinant":
        line = determinant_row(pts, ids, (robot.x, robot.y), epsilon, min_points)
        if line is None or side not in ("nearest", line.side):
            return None
        working, lines = line, [line]
    else:
        lines = ransac_rows(pts, ids, robot, ransac_threshold, ransac_iterations, min_points, seed)
        eligible = [line for line in lines if side in ("nearest", line.side)]
        if not eligible:
            return None
        working = _nearest_line(eligible, robot)
    centre = centre_line(lines[0], lines[1]) if len(lines) == 2 else None
    return RowFit(working=working, lines=tuple(lines), centre=centre)
