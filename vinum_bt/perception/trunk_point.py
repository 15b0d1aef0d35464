"""One point per trunk mask: which pixel, at which depth.

The paper takes the mask's centre pixel and asks Algorithm 2 for its depth. A trunk
mask is tall and thin, its centre often falls where the depth camera left a hole or
on a branch, and the mission wants the trunk where it meets the ground. The methods:

``center``
    the paper's choice: the mask centroid, depth by reliable depth (Algorithm 2);
``lower_band``
    the centroid of the mask's lowest ``band`` fraction of rows, depth the lower
    quartile of the valid depths under the mask there (robust to holes; the quartile,
    not the median, because a round trunk's silhouette edges are farther than its front);
``bottom_center``
    the mask's bottom centre (the trunk base), depth the lower quartile over its lowest rows.

Each returns a :class:`TrunkPixel` that also carries the mask's width in pixels where
the depth was taken (the centre row's for ``center``, else the median over the rows), so the pipeline can move from the visible
surface to the trunk axis. When a band has no valid depth the reliable depth at its
pixel is used instead. ``benchmarks/perception_trunk_point.py`` measures which is
best on simulated frames; docs/perception.md records the numbers: with the axis
correction the paper's ``center`` is the most accurate, so it is the default.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vinum_bt.perception.depth import ReliableDepth

__all__ = ["TrunkPixel", "METHODS", "trunk_pixel", "BOTTOM_ROWS"]

DepthAt = Callable[[int, int], float]
"""The reliable depth at column ``u``, row ``v`` of the (cropped) image a method sees."""

BOTTOM_ROWS = 4
"""How many of the mask's lowest rows ``bottom_center`` takes its depth from."""


@dataclass(frozen=True)
class TrunkPixel:
    """The chosen pixel ``(u, v)`` of a mask, its depth (metres, NaN if none) and width in pixels."""

    u: float
    v: float
    depth: float
    width_px: float


def _median_width(rows: np.ndarray) -> float:
    _, counts = np.unique(rows, return_counts=True)
    return float(np.median(counts)) if counts.size else 0.0


def _band_point(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, rows_from_bottom: int, v_at_bottom: bool) -> TrunkPixel:
    rows, cols = np.nonzero(mask)
    bottom = int(rows.max())
    keep = rows > bottom - rows_from_bottom
    rows, cols = rows[keep], cols[keep]
    u = float(cols.mean())
    v = float(bottom) if v_at_bottom else float(rows.mean())
    values = depth[rows, cols]
    values = values[np.isfinite(values)]
    z = float(np.percentile(values, 25)) if values.size else reliable(int(round(u)), int(round(v)))
    return TrunkPixel(u, v, z, _median_width(rows))


def center(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float) -> TrunkPixel:
    """The paper's point: the mask centroid at its reliable depth."""
    rows, cols = np.nonzero(mask)
    u, v = float(cols.mean()), float(rows.mean())
    row = int(round(v))
    return TrunkPixel(u, v, reliable(int(round(u)), row), float(np.count_nonzero(mask[row])))


def lower_band(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float) -> TrunkPixel:
    """The centroid of the lowest ``band`` of the mask's height, at the lower-quartile depth there."""
    rows = np.flatnonzero(mask.any(axis=1))
    height = int(rows[-1] - rows[0] + 1)
    return _band_point(mask, depth, reliable, max(1, math.ceil(band * height)), v_at_bottom=False)


def bottom_center(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float) -> TrunkPixel:
    """The mask's bottom centre (the trunk base), at the lower-quartile depth of its lowest rows."""
    return _band_point(mask, depth, reliable, BOTTOM_ROWS, v_at_bottom=True)


METHODS: dict[str, Callable[[np.ndarray, np.ndarray, DepthAt, float], TrunkPixel]] = {
    "center": center,
    "lower_band": lower_band,
    "bottom_center": bottom_center,
}
"""The trunk-point methods by name, as ``make_detector(trunk_point=...)`` accepts them."""


def trunk_pixel(method: str, mask: np.ndarray, depth: np.ndarray, reliable: ReliableDepth, band: float = 0.3, box: tuple[float, float, float, float] | None = None) -> TrunkPixel:
    """Apply the trunk-point ``method`` to a non-empty boolean ``mask`` (full image size).

    ``box`` (x0, y0, x1, y1), when given, must contain the mask: the method then runs
    on that crop only, which is what keeps a 640x480 frame's trunks under a millisecond.
    """
    x0, y0, x1, y1 = (0, 0, mask.shape[1], mask.shape[0]) if box is None else (int(box[0]), int(box[1]), int(math.ceil(box[2])), int(math.ceil(box[3])))
    crop = mask[y0:y1, x0:x1]
    if not crop.any():
        raise ValueError("trunk_pixel needs a non-empty mask inside its box")
    found = METHODS[method](crop, depth[y0:y1, x0:x1], lambda u, v: reliable(u + x0, v + y0), band)
    return TrunkPixel(found.u + x0, found.v + y0, found.depth, found.width_px)
