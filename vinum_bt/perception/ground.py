"""Which pixels of an RGB-D frame stand clear of the ground, from their depth and the camera's pose.

Some bark is the colour of the grass it grows from (grey bark with a green-yellow
cast, lichen), and no colour window tells the two apart. Geometry does: a trunk
stands up, the grass lies flat. Every pixel with depth is deprojected
(:mod:`~vinum_bt.perception.deproject`; each pixel's ray is worked out once per
calibration) and expressed in ``map`` with the frame's ``T_map_camera``; its height
is the map-frame ``z``. The ground's own height is
taken from the frame itself, the :data:`GROUND_QUANTILE` quantile of the heights
seen (the ground fills most of a vineyard frame, and nothing stands below it), so
the map frame's origin may sit at any height: at the base, at the feet, on the
ground. The ground is assumed flat across the frame; a slope across the view
raises one side of it by up to the slope times the view's width.

:func:`clear_of_ground` is the mask a colour segmenter's ``above_ground`` ranges
apply within (:mod:`~vinum_bt.perception.colour`).
"""

from __future__ import annotations

import functools

import numpy as np

from vinum_bt.frames import RGBDFrame
from vinum_bt.perception.deproject import deproject

__all__ = ["GROUND_QUANTILE", "pixel_heights", "clear_of_ground"]

GROUND_QUANTILE = 0.1
"""The ground's height in a frame: this quantile of its pixels' heights (the low tail of the ground's own depth noise, not a trunk's foot)."""


@functools.lru_cache(maxsize=4)
def _rays(shape: tuple[int, int], K: bytes, distortion: bytes) -> np.ndarray:
    """The camera-frame ray (x, y, 1) of every pixel, HxWx3: a camera's calibration does not change, so it is worked out once."""
    h, w = shape
    rows, cols = np.mgrid[0:h, 0:w]
    pixels = np.stack([cols.ravel(), rows.ravel()], axis=1).astype(np.float64)
    return deproject(pixels, np.ones(h * w), np.frombuffer(K).reshape(3, 3), np.frombuffer(distortion)).reshape(h, w, 3)


def pixel_heights(frame: RGBDFrame) -> np.ndarray:
    """The map-frame height (metres, HxW float) of every pixel of ``frame``; NaN where it has no depth."""
    K = np.ascontiguousarray(frame.K, dtype=np.float64)
    distortion = np.ascontiguousarray(frame.distortion, dtype=np.float64)
    rays = _rays(frame.shape, K.tobytes(), distortion.tobytes())
    T = np.asarray(frame.T_map_camera, dtype=np.float64)
    depth = np.where(frame.depth > 0, frame.depth, np.nan)  # NaN stays NaN
    return depth * (rays @ T[2, :3]) + T[2, 3]


def clear_of_ground(frame: RGBDFrame, clearance: float, max_range: float) -> np.ndarray:
    """A boolean HxW mask: the pixels of ``frame`` nearer than ``max_range`` (metres of depth) that stand more than ``clearance`` above its ground.

    None without depth. Beyond ``max_range`` the depth's noise alone lifts the ground
    past any clearance worth asking for, so no pixel there counts as clear.
    """
    heights = pixel_heights(frame)
    known = np.isfinite(heights)
    if not known.any():
        return np.zeros(frame.shape, dtype=bool)
    ground = float(np.quantile(heights[known][::7], GROUND_QUANTILE))  # a sample is plenty for a quantile
    with np.errstate(invalid="ignore"):
        return known & (frame.depth < max_range) & (heights > ground + clearance)
