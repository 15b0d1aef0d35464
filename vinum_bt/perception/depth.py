"""Reliable depth at a pixel: the paper's Algorithm 2, fast, with its loop as reference.

An RGB-D camera leaves holes (NaN) in its depth image, often exactly on thin trunks.
Algorithm 2 of the paper answers "how far is pixel (u, v)?" by growing a square
window around it, ``n_pixels`` (2) pixels per side per step, and returning the mean
of the valid depths in the first window that holds any, or NaN once the window covers
the whole image. The very first window already has half-width ``n_pixels``, so the
answer is always a small-window mean, never the lone centre pixel.

:func:`reliable_depth_reference` is a direct transcription of the paper's loop
(``nanmean`` over a fresh slice at every step: O(window area) per step).
:class:`ReliableDepth` gives the same values from two integral images (summed-area
tables) of the valid depths and of the valid count, built once per depth image: the
valid count of any window costs four look-ups, and because the windows are nested
the first step with a valid pixel is found by binary search, so a query costs
O(log(image size)). Tests check the two agree on random images with holes.

    >>> import numpy as np
    >>> depth = np.full((4, 6), np.nan, dtype=np.float32); depth[3, 5] = 2.0
    >>> ReliableDepth(depth)(0, 0)
    2.0
"""

from __future__ import annotations

import math
import warnings

import cv2
import numpy as np

__all__ = ["ReliableDepth", "reliable_depth_reference", "N_PIXELS"]

N_PIXELS = 2
"""How many pixels the window grows per side at each step (the paper's ``nPixels``)."""


def _check_point(shape: tuple[int, int], u: int, v: int) -> None:
    h, w = shape
    if not (0 <= u < w and 0 <= v < h):
        raise ValueError(f"pixel (u={u}, v={v}) is outside the {w}x{h} depth image")


def reliable_depth_reference(depth: np.ndarray, u: int, v: int, n_pixels: int = N_PIXELS) -> float:
    """The paper's Algorithm 2 loop, transcribed: the depth (metres) at column ``u``, row ``v``.

    Kept as the executable specification that :class:`ReliableDepth` is tested against;
    the pipeline uses the fast class.
    """
    h, w = depth.shape
    _check_point((h, w), u, v)
    real_z = math.nan
    i = 1
    min_y, max_y, min_x, max_x = v, v, u, u
    while math.isnan(real_z) and not (min_y == 0 and min_x == 0 and max_y == h - 1 and max_x == w - 1):
        min_y = int(np.clip(v - i * n_pixels, 0, h - 1))
        max_y = int(np.clip(v + i * n_pixels, 0, h - 1))
        min_x = int(np.clip(u - i * n_pixels, 0, w - 1))
        max_x = int(np.clip(u + i * n_pixels, 0, w - 1))
        sub_img = depth[min_y : max_y + 1, min_x : max_x + 1]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # nanmean of an all-NaN window
            real_z = float(np.nanmean(np.asarray(sub_img)))
        i += 1
    return real_z


class ReliableDepth:
    """Algorithm 2 over one depth image, answered from integral images.

    Build it once per frame (O(pixels)), then call it for any number of pixels. Only
    NaN and infinities count as holes; ``depth`` is HxW metres as the robot port gives.
    """

    def __init__(self, depth: np.ndarray, n_pixels: int = N_PIXELS) -> None:
        if depth.ndim != 2:
            raise ValueError(f"depth must be an HxW image, got shape {depth.shape}")
        if n_pixels < 1:
            raise ValueError(f"n_pixels must be >= 1, got {n_pixels}")
        self.shape: tuple[int, int] = (int(depth.shape[0]), int(depth.shape[1]))
        self.n_pixels = n_pixels
        depth = np.asarray(depth, dtype=np.float32)
        valid = np.isfinite(depth)
        # Summed-area tables with a zero first row and column, S[y, x] = sum over [0, y) x [0, x),
        # by OpenCV (about 20x faster than two numpy cumsums); sums accumulate in float64.
        self._sum = cv2.integral(np.where(valid, depth, np.float32(0.0)), sdepth=cv2.CV_64F)
        self._count = cv2.integral(valid.view(np.uint8), sdepth=cv2.CV_32S)

    def _window(self, u: int, v: int, step: int) -> tuple[int, int, int, int]:
        h, w = self.shape
        r = step * self.n_pixels
        return max(v - r, 0), min(v + r, h - 1), max(u - r, 0), min(u + r, w - 1)

    @staticmethod
    def _box(table: np.ndarray, y0: int, y1: int, x0: int, x1: int) -> float:
        return table[y1 + 1, x1 + 1] - table[y0, x1 + 1] - table[y1 + 1, x0] + table[y0, x0]

    def __call__(self, u: int, v: int) -> float:
        """The reliable depth (metres) at column ``u``, row ``v``; NaN when the image has none."""
        h, w = self.shape
        _check_point(self.shape, u, v)
        if h == 1 and w == 1:
            return math.nan  # the paper's loop never runs: its first window is already the image
        # The last step is the first whose window covers the whole image.
        last = max(1, math.ceil(max(v, h - 1 - v, u, w - 1 - u) / self.n_pixels))
        if self._box(self._count, *self._window(u, v, last)) == 0:
            return math.nan
        lo, hi = 1, last  # invariant: the window at step `hi` holds a valid pixel
        while lo < hi:
            mid = (lo + hi) // 2
            if self._box(self._count, *self._window(u, v, mid)) > 0:
                hi = mid
            else:
                lo = mid + 1
        window = self._window(u, v, hi)
        return float(self._box(self._sum, *window) / self._box(self._count, *window))
