"""The one interface every trunk segmenter implements: an image in, instances out.

An :class:`Instance` is one segmented object: a boolean mask the size of the image,
its box ``(x0, y0, x1, y1)`` in pixels (x1, y1 exclusive, as COCO and torchvision
use; the mask lies inside it, so consumers may work on the box's crop), a confidence ``score`` in [0, 1] and a class ``label`` (``"trunk"``, ``"ball"``).
A :class:`Segmenter` turns an RGB image into a list of them; the colour segmenter
and Mask R-CNN both do, so the trunk detector, the ``vinum detector predict``
overlay and the benchmarks do not care which one runs. ``slow`` tells the mission
whether a call may take longer than a tick (then it runs on a worker thread).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Instance", "Segmenter", "box_of_mask"]


@dataclass(frozen=True)
class Instance:
    """One segmented object in one image."""

    mask: np.ndarray
    box: tuple[float, float, float, float]
    score: float
    label: str

    @property
    def area(self) -> int:
        """The mask's area in pixels."""
        return int(np.count_nonzero(self.mask))


def box_of_mask(mask: np.ndarray) -> tuple[float, float, float, float]:
    """The tight box ``(x0, y0, x1, y1)`` of a boolean mask (x1, y1 exclusive); zeros when empty."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return (0.0, 0.0, 0.0, 0.0)
    return (float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))


@runtime_checkable
class Segmenter(Protocol):
    """Image -> instances. ``rgb`` is HxWx3 uint8 in RGB order."""

    name: str
    slow: bool

    def segment(self, rgb: np.ndarray) -> list[Instance]:
        """The instances found in ``rgb``, best score first."""
        ...
