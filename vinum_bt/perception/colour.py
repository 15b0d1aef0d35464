"""The colour segmenter: HSV ranges, morphology and connected components.

What the paper used in the lab (red balls standing in for vines) and what finds the
simulator's bark-brown trunks: convert to HSV (OpenCV's scale: hue 0-179, saturation
and value 0-255), keep the pixels inside any of the configured ranges (red needs two,
one each side of hue 0), open the mask to drop specks, close it to bridge small gaps,
and make one :class:`~vinum_bt.perception.segmenter.Instance` per connected blob at
least ``min_area_px`` large. The ranges live in ``config/perception.yaml``
(:mod:`vinum_bt.perception.config`), never in this code. A colour match carries no
confidence of its own, so every instance scores 1.0.

**Calibrating to the row** (``adapt: true``, the ``bark_robust`` setting). Bark comes
in every shade from brown to grey, and a window wide enough for all of them also
holds the fog-faded ground and a dim post. With ``adapt`` the configured ranges are
the *envelope*, the natural range of bark: hue red-orange to yellow, saturation above
a grey post's, value above the shadows'. The segmenter learns the bark of the row it
sees from the first ``adapt_trunks`` trunk-shaped blobs (at least
:data:`TRUNK_ASPECT` times as tall as wide, clear of the image's sides): their pixels'
2nd-98th percentiles of hue, saturation and value, widened by :data:`MARGIN`. From
then on a pixel is bark when it lies inside the envelope *and* inside the learned
window, so what the learning sees can narrow the window but never move it outside
the envelope: a green canopy or a grey post or stake is never learned, however many
frames show it. Hue is learned on a scale turned by :data:`HUE_TURN` so that the
reds either side of hue 0 are one interval. One segmenter learns once per run (the
mission caches its detector); :meth:`ColourSegmenter.learned` shows the window.

**Bark the colour of the grass** (``above_ground`` ranges). Grey bark with a
green-yellow cast has the grass's hue and saturation, so no window of colour alone
can hold it and leave the ground out. A range marked ``above_ground`` holds such
colours, and applies only to the pixels the frame's depth shows standing more than
``ground_clearance_m`` above the ground, within ``ground_range_m`` (:func:`~vinum_bt.perception.ground.clear_of_ground`,
passed to :meth:`ColourSegmenter.segment` by the trunk detector). On an image alone
(a COCO dataset, ``vinum detector predict``) those ranges are left out.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np

from vinum_bt.perception.segmenter import Instance

__all__ = ["HsvRange", "ColourConfig", "ColourSegmenter", "TRUNK_ASPECT", "MARGIN", "HUE_TURN"]

TRUNK_ASPECT = 2.5
"""A blob at least this many times as tall as wide (its box) is trunk-shaped: what ``adapt`` learns from."""

MARGIN = (8, 20, 25)
"""How far (hue, saturation, value, OpenCV's scale) the learned window reaches beyond its pixels' 2nd-98th percentiles:
the per-vine variation of a row's bark and the shading round a trunk (a hue margin of 4 lost a fifth of a grey row's
trunks, frame by frame: benchmarks/bark_shades.py)."""

HUE_TURN = 30
"""Hue is learned as ``(h + HUE_TURN) mod 180``: bark's reds below 180 and oranges above 0 become one interval."""


@dataclass(frozen=True)
class HsvRange:
    """Inclusive HSV bounds ``(h, s, v)`` on OpenCV's scale (h 0-179, s and v 0-255).

    ``above_ground``: the range holds the ground's own colours too, so it applies only
    to pixels known to stand clear of the ground (the module docstring).
    """

    low: tuple[int, int, int]
    high: tuple[int, int, int]
    above_ground: bool = False


@dataclass(frozen=True)
class ColourConfig:
    """One colour segmenter: which ranges make ``label``, and how the mask is cleaned.

    ``open_px`` / ``close_px`` are the diameters of the elliptical kernels of the
    opening and closing (0 skips that step); blobs under ``min_area_px`` are dropped.
    ``adapt`` learns the row's own window inside the ranges from the first
    ``adapt_trunks`` trunk-shaped blobs (the module docstring). ``ground_clearance_m``:
    how far above the ground (metres) a pixel must stand for the ``above_ground``
    ranges to apply to it, and ``ground_range_m`` how near (metres of depth): beyond
    it the depth's noise lifts the ground itself past the clearance.
    """

    label: str
    ranges: tuple[HsvRange, ...]
    open_px: int = 3
    close_px: int = 5
    min_area_px: int = 100
    adapt: bool = False
    adapt_trunks: int = 6
    ground_clearance_m: float = 0.06
    ground_range_m: float = 8.0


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
        self._bounds = [(np.array(r.low, np.uint8), np.array(r.high, np.uint8), r.above_ground) for r in config.ranges]
        self._window: tuple[np.ndarray, np.ndarray] | None = None  # learned, on the turned-hue scale
        self._samples: list[np.ndarray] = []

    def relaxed(self) -> ColourSegmenter:
        """This segmenter with its thresholds relaxed, for a second look where a vine is expected.

        The whole of the configured ranges (no learned window: a one-off darker or paler
        vine the row's window leaves out) and blobs down to a third of ``min_area_px``
        (a thin or partly hidden trunk).
        """
        config = dataclasses.replace(self.config, adapt=False, min_area_px=max(1, self.config.min_area_px // 3))
        return ColourSegmenter(config, name=f"{self.name} (relaxed)")

    def learned(self) -> HsvRange | None:
        """The window learned from the row's trunks (hue on OpenCV's scale, low > high where it wraps past 0); None before."""
        if self._window is None:
            return None
        low, high = (tuple(int(v) for v in b) for b in self._window)
        unturn = [(h - HUE_TURN) % 180 for h in (low[0], high[0])]
        return HsvRange((unturn[0], low[1], low[2]), (unturn[1], high[1], high[2]))

    @property
    def needs_ground(self) -> bool:
        """True when a range is ``above_ground``: :meth:`segment` wants the frame's mask of pixels clear of the ground."""
        return any(r.above_ground for r in self.config.ranges)

    def _mask(self, rgb: np.ndarray, above_ground: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """The cleaned uint8 mask (255 inside the ranges, and inside the learned window once there is one) and the HSV image it was taken on."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"expected an HxWx3 uint8 RGB image, got {rgb.dtype} {rgb.shape}")
        if above_ground is not None and above_ground.shape != rgb.shape[:2]:
            raise ValueError(f"the above-ground mask is {above_ground.shape}, the image {rgb.shape[:2]}: they must be the same size")
        hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
        if self.config.adapt:
            hsv[..., 0] = (hsv[..., 0] + HUE_TURN) % 180  # OpenCV's hue is 0-179: no overflow in uint8
        mask = np.zeros(hsv.shape[:2], np.uint8)
        clear = above_ground.astype(np.uint8) * 255 if above_ground is not None else None
        for low, high, grounded in self._bounds:
            if grounded and clear is None:
                continue  # the ground's own colours, and nothing to tell the ground by
            for part in self._turned(low, high):
                inside = cv2.inRange(hsv, *part)
                mask = cv2.bitwise_or(mask, cv2.bitwise_and(inside, clear) if grounded and clear is not None else inside)
        if self._window is not None:
            mask = cv2.bitwise_and(mask, cv2.inRange(hsv, *self._window))
        if self._open is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._open)
        if self._close is not None:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._close)
        return mask, hsv

    def _turned(self, low: np.ndarray, high: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """A configured range on the scale the mask is taken on: itself, or with ``adapt`` the turned hue (two parts where it spans the turn's seam)."""
        if not self.config.adapt:
            return [(low, high)]
        seam = 180 - HUE_TURN  # hues from here on turn to 0 and up
        parts = []
        if low[0] < seam:
            parts.append(((int(low[0]) + HUE_TURN, low[1], low[2]), (min(int(high[0]), seam - 1) + HUE_TURN, high[1], high[2])))
        if high[0] >= seam:
            parts.append(((max(int(low[0]), seam) - seam, low[1], low[2]), (int(high[0]) - seam, high[1], high[2])))
        return [(np.array(lo, np.uint8), np.array(hi, np.uint8)) for lo, hi in parts]

    def _learn(self, hsv: np.ndarray, instances: list[Instance], width: int) -> None:
        """Take the pixels of trunk-shaped instances; with ``adapt_trunks`` of them, fix the learned window."""
        for i in instances:
            x0, y0, x1, y1 = i.box
            if y1 - y0 >= TRUNK_ASPECT * (x1 - x0) and x0 > 0 and x1 < width:
                self._samples.append(hsv[i.mask])
        if len(self._samples) >= self.config.adapt_trunks:
            pixels = np.concatenate(self._samples).astype(float)
            parts = [part for low, high, _ in self._bounds for part in self._turned(low, high)]
            hull_low, hull_high = np.min([lo for lo, _ in parts], axis=0), np.max([hi for _, hi in parts], axis=0)
            low = np.maximum(np.percentile(pixels, 2, axis=0) - MARGIN, hull_low)  # never beyond the envelope
            high = np.minimum(np.percentile(pixels, 98, axis=0) + MARGIN, hull_high)
            self._window = (np.clip(low, 0, 255).astype(np.uint8), np.clip(high, 0, 255).astype(np.uint8))
            self._samples = []

    def segment(self, rgb: np.ndarray, above_ground: np.ndarray | None = None) -> list[Instance]:
        """One instance per connected blob of in-range colour, largest first (learning the row's window first with ``adapt``).

        ``above_ground``: the HxW boolean mask of pixels standing clear of the ground
        (:func:`~vinum_bt.perception.ground.clear_of_ground`), within which the
        ``above_ground`` ranges apply; without it they do not.
        """
        mask, hsv = self._mask(rgb, above_ground)
        instances = self._instances(mask)
        if self.config.adapt and self._window is None:
            self._learn(hsv, instances, rgb.shape[1])
        return instances

    def _instances(self, mask: np.ndarray) -> list[Instance]:
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        blobs = [i for i in range(1, count) if stats[i, cv2.CC_STAT_AREA] >= self.config.min_area_px]
        blobs.sort(key=lambda i: -int(stats[i, cv2.CC_STAT_AREA]))
        instances = []
        for i in blobs:
            x, y, w, h = (int(stats[i, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
            mask = np.zeros(labels.shape, dtype=bool)
            mask[y : y + h, x : x + w] = labels[y : y + h, x : x + w] == i
            instances.append(Instance(mask=mask, box=(float(x), float(y), float(x + w), float(y + h)), score=1.0, label=self.config.label))
        return instances
