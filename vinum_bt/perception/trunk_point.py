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
    the mask's bottom centre (the trunk base), depth the lower quartile over its lowest rows;
``sphere``
    for round targets (the lab's balls): a sphere's silhouette is a cone of viewing
    rays around the ray to its centre, so the cone fitted to the mask's outline rays
    (the camera intrinsics needed) gives the centre's direction and the angular
    radius - leaving out the outline along the crop's border, where the image edge cut
    the ball off, so a ball half out of the frame still gets its own centre (the
    centroid of a cut disc lies inside the part seen, 2-4 cm off at 1 m, and off-axis
    a sphere's image is an ellipse whose centre is not the centre's image). An outline
    of fewer than ``MIN_OUTLINE_PX`` pixels, or one that spans less than ``SPHERE_MIN_ARC``
    around the fitted axis (a sliver of a ball at the image's edge), gives no point at
    all (NaN depth; the pipeline drops the mask): a cone fitted to a short arc is
    ill-conditioned, and on the lab balls such slivers put the centre up to 7 cm off where
    arcs of a quarter turn or more stay within 0.4 cm. Each valid
    depth inside the cone then gives the centre's range (the ray at angle ``b`` from
    the axis meets the front at ``R (cos b - sqrt(sin^2 a - sin^2 b))``); their median
    is the range. The point returned is the centre itself, width 0: no axis correction.

Each returns a :class:`TrunkPixel` that also carries the mask's width in pixels where
the depth was taken (the centre row's for ``center``, else the median over the rows;
0 for ``sphere``, whose point is already the centre), so the pipeline can move from the visible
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

__all__ = ["TrunkPixel", "METHODS", "trunk_pixel", "fit_cone", "BOTTOM_ROWS", "SPHERE_MAX_S", "DEPTH_GATE_M", "DEPTH_GATE_FRACTION", "MIN_OUTLINE_PX", "SPHERE_MIN_ARC", "arc_span"]

DepthAt = Callable[[int, int], float]
"""The reliable depth at column ``u``, row ``v`` of the (cropped) image a method sees."""

BOTTOM_ROWS = 4
"""How many of the mask's lowest rows ``bottom_center`` takes its depth from."""

SPHERE_MAX_S = 0.8
"""``sphere`` takes the depths of pixels within this fraction of the silhouette's angle (the rim is steep)."""

DEPTH_GATE_M = 0.2
DEPTH_GATE_FRACTION = 0.1
"""A band's pixels farther than ``max(DEPTH_GATE_M, DEPTH_GATE_FRACTION * z)`` from its depth ``z`` belong to another trunk."""

MIN_OUTLINE_PX = 8
"""``sphere`` gives no point from a mask with fewer outline pixels than this off the image edge (a speck)."""

SPHERE_MIN_ARC = math.pi / 2
"""``sphere`` gives no point from an outline spanning less than this angle (radians) around its cone's axis."""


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
    values = depth[rows, cols]
    valid = np.isfinite(values)
    z = math.nan
    if valid.any():
        z = float(np.percentile(values[valid], 25))
        # a blob that merged this trunk with one behind it (or beside it, farther): keep the band's pixels at this trunk's depth
        # (a pixel without depth is no sign of another trunk: it stays)
        near = ~valid | (np.abs(values - z) <= max(DEPTH_GATE_M, DEPTH_GATE_FRACTION * z))
        rows, cols = rows[near], cols[near]
    u = float(cols.mean())
    v = float(bottom) if v_at_bottom else float(rows.mean())
    if math.isnan(z):
        z = reliable(int(round(u)), int(round(v)))
    return TrunkPixel(u, v, z, _median_width(rows))


def center(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float, intrinsics: np.ndarray | None = None) -> TrunkPixel:
    """The paper's point: the mask centroid at its reliable depth."""
    rows, cols = np.nonzero(mask)
    u, v = float(cols.mean()), float(rows.mean())
    row = int(round(v))
    return TrunkPixel(u, v, reliable(int(round(u)), row), float(np.count_nonzero(mask[row])))


def lower_band(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float, intrinsics: np.ndarray | None = None) -> TrunkPixel:
    """The centroid of the lowest ``band`` of the mask's height, at the lower-quartile depth there."""
    rows = np.flatnonzero(mask.any(axis=1))
    height = int(rows[-1] - rows[0] + 1)
    return _band_point(mask, depth, reliable, max(1, math.ceil(band * height)), v_at_bottom=False)


def bottom_center(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float, intrinsics: np.ndarray | None = None) -> TrunkPixel:
    """The mask's bottom centre (the trunk base), at the lower-quartile depth of its lowest rows."""
    return _band_point(mask, depth, reliable, BOTTOM_ROWS, v_at_bottom=True)


def _rays(u: np.ndarray, v: np.ndarray, intrinsics: np.ndarray) -> np.ndarray:
    """Unit viewing rays (N x 3, camera frame) of pixels ``(u, v)`` under the pinhole ``intrinsics``."""
    k = np.asarray(intrinsics, float)
    rays = np.column_stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones(u.size)])
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


def fit_cone(rays: np.ndarray) -> tuple[np.ndarray, float]:
    """The axis (unit) and half-angle (radians) of the cone through N x 3 unit ``rays`` (N >= 3).

    A sphere's silhouette is such a cone around the ray to its centre: ``axis . ray =
    cos(half_angle)`` for every outline ray, linear in ``m = axis / cos(half_angle)``.
    """
    m, *_ = np.linalg.lstsq(np.asarray(rays, float), np.ones(len(rays)), rcond=None)
    norm = float(np.linalg.norm(m))
    return m / norm, math.acos(min(1.0, 1.0 / norm))


def arc_span(rays: np.ndarray, axis: np.ndarray) -> float:
    """The angle (radians, 0 to 2 pi) that unit ``rays`` (N x 3) span around the cone ``axis``:
    a full silhouette's outline spans nearly 2 pi, a ball cut in half by the image edge pi."""
    side = np.cross(axis, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    up = np.cross(axis, side)
    angles = np.sort(np.arctan2(rays @ up, rays @ side))
    gaps = np.diff(np.concatenate([angles, [angles[0] + 2.0 * math.pi]]))
    return float(2.0 * math.pi - gaps.max())


def sphere(mask: np.ndarray, depth: np.ndarray, reliable: DepthAt, band: float, intrinsics: np.ndarray | None) -> TrunkPixel:
    """The centre of a ball: silhouette cone from the outline (cut-off part ignored), range from the depths;
    NaN depth (no point) where the outline is too short an arc to fit."""
    if intrinsics is None:
        raise ValueError("the sphere trunk point needs the camera intrinsics")
    inner = np.zeros_like(mask)
    inner[1:-1, 1:-1] = mask[1:-1, 1:-1] & mask[:-2, 1:-1] & mask[2:, 1:-1] & mask[1:-1, :-2] & mask[1:-1, 2:]
    outline = mask & ~inner
    outline[[0, -1], :] = False  # the crop's border: where the image edge cuts a ball off
    outline[:, [0, -1]] = False
    rows, cols = np.nonzero(outline)
    mask_rows, mask_cols = np.nonzero(mask)
    no_point = TrunkPixel(float(mask_cols.mean()), float(mask_rows.mean()), math.nan, 0.0)
    if rows.size < MIN_OUTLINE_PX:
        return no_point
    outline_rays = _rays(cols.astype(float), rows.astype(float), intrinsics)
    axis, half_angle = fit_cone(outline_rays)
    if arc_span(outline_rays, axis) < SPHERE_MIN_ARC:
        return no_point
    # outline pixel centres lie half a pixel inside the silhouette: the cone is widened by that
    half_angle += 0.5 / float(np.asarray(intrinsics)[0, 0])
    z = depth[mask_rows, mask_cols]
    rays = _rays(mask_cols.astype(float), mask_rows.astype(float), intrinsics)
    beta = np.arccos(np.clip(rays @ axis, -1.0, 1.0))
    keep = np.isfinite(z) & (beta < SPHERE_MAX_S * half_angle)
    if int(keep.sum()) < 3:
        return center(mask, depth, reliable, band, intrinsics)
    # a ray at angle beta from the axis meets the front of a ball of centre range R at
    # R (cos beta - sqrt(sin^2 a - sin^2 beta)): each valid depth gives R
    seen = z[keep] / rays[keep, 2]
    cut = np.sqrt(np.maximum(math.sin(half_angle) ** 2 - np.sin(beta[keep]) ** 2, 0.0))
    centre = float(np.median(seen / (np.cos(beta[keep]) - cut))) * axis
    k = np.asarray(intrinsics, float)
    u, v = k[0, 0] * centre[0] / centre[2] + k[0, 2], k[1, 1] * centre[1] / centre[2] + k[1, 2]
    return TrunkPixel(float(u), float(v), float(centre[2]), 0.0)


METHODS: dict[str, Callable[[np.ndarray, np.ndarray, DepthAt, float, np.ndarray | None], TrunkPixel]] = {
    "center": center,
    "lower_band": lower_band,
    "bottom_center": bottom_center,
    "sphere": sphere,
}
"""The trunk-point methods by name, as ``make_detector(trunk_point=...)`` accepts them."""


def trunk_pixel(
    method: str,
    mask: np.ndarray,
    depth: np.ndarray,
    reliable: ReliableDepth,
    band: float = 0.3,
    box: tuple[float, float, float, float] | None = None,
    intrinsics: np.ndarray | None = None,
) -> TrunkPixel:
    """Apply the trunk-point ``method`` to a non-empty boolean ``mask`` (full image size).

    ``box`` (x0, y0, x1, y1), when given, must contain the mask: the method then runs
    on that crop only, which is what keeps a 640x480 frame's trunks under a millisecond.
    ``intrinsics`` (the 3 x 3 camera matrix K) is needed by ``sphere`` only.
    """
    x0, y0, x1, y1 = (0, 0, mask.shape[1], mask.shape[0]) if box is None else (int(box[0]), int(box[1]), int(math.ceil(box[2])), int(math.ceil(box[3])))
    crop = mask[y0:y1, x0:x1]
    if not crop.any():
        raise ValueError("trunk_pixel needs a non-empty mask inside its box")
    k = None
    if intrinsics is not None:  # the same camera, its principal point moved into the crop
        k = np.array(intrinsics, float)
        k[0, 2] -= x0
        k[1, 2] -= y0
    found = METHODS[method](crop, depth[y0:y1, x0:x1], lambda u, v: reliable(u + x0, v + y0), band, k)
    return TrunkPixel(found.u + x0, found.v + y0, found.depth, found.width_px)
