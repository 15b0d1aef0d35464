"""The colour segmenter: HSV ranges, morphology and connected components.

What the paper used in the lab (red balls standing in for vines) and what finds the
simulator's bark-brown trunks: convert to HSV (OpenCV's scale: hue 0-179, saturation
and value 0-255), keep the pixels inside any of the configured ranges (red needs two,
one each side of hue 0), open the mask to drop specks, close it to bridge small gaps,
and make one :class:`~vinum_bt.perception.segmenter.Instance` per connected blob at
least ``min_area_px`` large. The ranges live in ``config/perception.yaml``
(:mod:`vinum_bt.perception.config`), never in this code. A colour match carries no
confidence of its own, so every instance scores 1.0.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from vinum_bt.perception.segmenter import Instance

__all__ = ["HsvRange", "ColourConfig", "ColourSegmenter"]


@dataclass(frozen=True)
class HsvRange:
    """Inclusive HSV bounds ``(h, s, v)`` on OpenCV's scale (h 0-179, s and v 0-255)."""

    low: tuple[int, int, int]
    high: tuple[int, int, int]


@dataclass(frozen=True)
class ColourConfig:
    """One colour segmenter: which ranges make ``label``, and how the mask is cleaned.

    ``open_px`` / ``close_px`` are the diameters of the elliptical kernels of the
    opening and closing (0 skips that step); blobs under ``min_area_px`` are dropped.
    """

    label: str
    ranges: tuple[HsvRange, ...]
    open_px: int = 3
    close_px: int = 5
    min_area_px: int = 100


def _kernel(diameter: int) -> np.ndarray | None:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (diameter, diameter)) if diameter > 0 else None


class ColourSegmenter:
    """A :class:`~vinum_bt.perception.segmenter.Segmenter` made of HSV ranges."""

    slow = False

    def __init__(self, config: ColourConfig, name: str = "colour") -> None:
        if not config.ranges:
            raise ValueError("a colour segmenter needs at least one HSV range")
        self.config = config
        self.name = name
        self._open = _kernel(config.open_px)
        self._close = _kernel(config.close_px)
        self._bounds = [(np.array(r.low, np.uint8), np.array(r.high, np.uint8)) for r in config.ranges]

    def colour_mask(self, rgb: np.ndarray) -> np.ndarray:
        """The cleaned uint8 mask (255 inside the ranges) of an RGB image."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"expected an HxWx3 uint8 RGB image, got {rgb.dtype} {rgb.shape}")
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        mask = cv2.inRange(hsv, *self._bounds[0])
        for low, high in self._bounds[1:]:
            mask = cv2.bitwise_or(mask, cv2.inRange(hsv, low, high))
        if self._open is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open)
        if self._close is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
        return mask

    def segment(self, rgb: np.ndarray) -> list[Instance]:
        """One instance per connected blob of in-range colour, largest first."""
        count, labels, stats, _ = cv2.connectedComponentsWithStats(self.colour_mask(rgb), connectivity=8)
        blobs = [i for i in range(1, count) if stats[i, cv2.CC_STAT_AREA] >= self.config.min_area_px]
        blobs.sort(key=lambda i: -int(stats[i, cv2.CC_STAT_AREA]))
        instances = []
        for i in blobs:
            x, y, w, h = (int(stats[i, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
            mask = np.zeros(labels.shape, dtype=bool)
            mask[y : y + h, x : x + w] = labels[y : y + h, x : x + w] == i
            instances.append(Instance(mask=mask, box=(float(x), float(y), float(x + w), float(y + h)), score=1.0, label=self.config.label))
        return instances
