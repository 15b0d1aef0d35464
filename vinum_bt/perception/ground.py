"""Which pixels of an RGB-D frame stand clear of the ground, from their depth and the camera's pose.

Some bark is the colour of the grass it grows from (grey bark with a green-yellow
cast, lichen), and no colour window tells the two apart. Geometry does: a trunk
stands up, the grass lies flat. Every pixel with depth is deprojected
(:mod:`~vinum_bt.perception.deproject`; each pixel's ray is worked out once per
calibration) and expressed in ``map`` with the frame's ``T_map_camera``.

The ground is a plane fitted to the frame itself (:func:`fit_ground`): first through
the lowest :data:`GROUND_SHARE` of the points (the ground fills most of a vineyard
frame, and nothing stands below it), then again through the points near that plane
(:data:`GROUND_BANDS`), so a trunk's foot does not tilt it. So the map frame's origin
may sit at any height (at the base, at the feet, on the ground), and a hillside row's
slope across the view is the ground's, not a trunk's. A fit steeper than
:data:`MAX_SLOPE` is no ground a quadruped works on: the ground is then level, at the
frame's lowest tenth of heights.

:func:`clear_of_ground` is the mask a colour segmenter's ``above_ground`` ranges
apply within (:mod:`~vinum_bt.perception.colour`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from vinum_bt.frames import RGBDFrame
from vinum_bt.perception.deproject import deproject

__all__ = ["GROUND_SHARE", "GROUND_BANDS", "MAX_SLOPE", "pixel_points", "fit_ground", "clear_of_ground"]

GROUND_SHARE = 0.6
"""The first ground plane is fitted through this share of a frame's points, the lowest."""

GROUND_BANDS = (0.15, 0.05)
"""... and then, in turn, through the points within this many metres of the plane so far."""

MAX_SLOPE = 0.5
"""The steepest ground plane believed (rise over run, about 27 degrees); steeper, the ground is level."""

_SAMPLE = 8
"""The ground is fitted through every this-many-th pixel of every this-many-th row (4 800 points of a 640x480 frame): a plane needs no more."""


@functools.lru_cache(maxsize=4)
def _rays(shape: tuple[int, int], K: bytes, distortion: bytes) -> np.ndarray:
    """The camera-frame ray (x, y, 1) of every pixel, HxWx3: a camera's calibration does not change, so it is worked out once."""
    h, w = shape
    rows, cols = np.mgrid[0:h, 0:w]
    pixels = np.stack([cols.ravel(), rows.ravel()], axis=1).astype(np.float64)
    return deproject(pixels, np.ones(h * w), np.frombuffer(K).reshape(3, 3), np.frombuffer(distortion)).reshape(h, w, 3)


def _geometry(frame: RGBDFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The frame's per-pixel rays (HxWx3), its depth with NaN where there is none (HxW) and ``T_map_camera``."""
    K = np.ascontiguousarray(frame.K, dtype=np.float64)
    distortion = np.ascontiguousarray(frame.distortion, dtype=np.float64)
    rays = _rays(frame.shape, K.tobytes(), distortion.tobytes())
    depth = np.where(frame.depth > 0, frame.depth, np.nan)  # NaN stays NaN
    return rays, depth, np.asarray(frame.T_map_camera, dtype=np.float64)


def _points(rays: np.ndarray, depth: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Map-frame points (rows x columns x 3) of pixels' ``rays`` at their ``depth``, with the camera pose ``T``."""
    return depth[..., None] * (rays @ T[:3, :3].T) + T[:3, 3]


def pixel_points(frame: RGBDFrame, step: int = 1) -> np.ndarray:
    """The map-frame point (metres) of every ``step``-th pixel of every ``step``-th row of ``frame`` (an array of rows x columns x 3); NaN where it has no depth."""
    rays, depth, T = _geometry(frame)
    return _points(rays[::step, ::step], depth[::step, ::step], T)


def _plane(points: np.ndarray) -> tuple[float, float, float]:
    """The least-squares plane ``z = a x + b y + c`` through ``points`` (Nx3)."""
    design = np.column_stack([points[:, 0], points[:, 1], np.ones(len(points))])
    (a, b, c), *_ = np.linalg.lstsq(design, points[:, 2], rcond=None)
    return float(a), float(b), float(c)


def fit_ground(points: np.ndarray) -> tuple[float, float, float]:
    """The ground plane ``z = a x + b y + c`` (map frame) under ``points`` (Nx3, finite, at least 3): the module docstring."""
    z = points[:, 2]
    plane = _plane(points[z <= np.quantile(z, GROUND_SHARE)])
    for band in GROUND_BANDS:
        near = np.abs(z - (plane[0] * points[:, 0] + plane[1] * points[:, 1] + plane[2])) < band
        if np.count_nonzero(near) < 3:
            break
        plane = _plane(points[near])
    if math.hypot(plane[0], plane[1]) > MAX_SLOPE:
        return 0.0, 0.0, float(np.quantile(z, 0.1))
    return plane


def clear_of_ground(frame: RGBDFrame, clearance: float, max_range: float) -> np.ndarray:
    """A boolean HxW mask: the pixels of ``frame`` nearer than ``max_range`` (metres of depth) that stand more than ``clearance`` above its ground.

    Nothing is clear without depth. Beyond ``max_range`` the depth's noise alone lifts
    the ground past any clearance worth asking for, so no pixel there counts as clear,
    and those pixels do not go into the ground's fit either.
    """
    rays, depth, T = _geometry(frame)
    with np.errstate(invalid="ignore"):
        near = depth < max_range  # NaN depth is not < anything
    sample = _points(rays[::_SAMPLE, ::_SAMPLE], depth[::_SAMPLE, ::_SAMPLE], T)[near[::_SAMPLE, ::_SAMPLE]]
    if len(sample) < 3:
        return np.zeros(frame.shape, dtype=bool)
    a, b, c = fit_ground(sample)
    # a pixel's height over the plane, z - a x - b y - c, is linear in its depth along its ray
    over = depth * (rays @ (T[2, :3] - a * T[0, :3] - b * T[1, :3])) + (T[2, 3] - a * T[0, 3] - b * T[1, 3] - c)
    with np.errstate(invalid="ignore"):
        return near & (over > clearance)
