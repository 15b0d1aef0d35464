"""Drawing segmented instances over an image, for ``vinum detector predict`` and reports.

Each instance gets a colour from a fixed palette: its mask is blended in at 45 %,
its box outlined, and ``label score`` written above the box.
"""

from __future__ import annotations

import cv2
import numpy as np

from vinum_bt.perception.segmenter import Instance

__all__ = ["draw_instances", "PALETTE"]

PALETTE: tuple[tuple[int, int, int], ...] = ((0, 200, 255), (255, 0, 200), (60, 255, 60), (255, 200, 0), (120, 120, 255), (255, 120, 60))
"""RGB colours given to instances in turn."""


def draw_instances(rgb: np.ndarray, instances: list[Instance], alpha: float = 0.45) -> np.ndarray:
    """A copy of ``rgb`` with the ``instances`` drawn on it."""
    out = rgb.copy()
    for index, inst in enumerate(instances):
        colour = np.array(PALETTE[index % len(PALETTE)], np.float32)
        out[inst.mask] = (out[inst.mask].astype(np.float32) * (1.0 - alpha) + colour * alpha).astype(np.uint8)
        x0, y0, x1, y1 = (int(round(c)) for c in inst.box)
        bgr_free = tuple(int(c) for c in colour)
        cv2.rectangle(out, (x0, y0), (max(x0, x1 - 1), max(y0, y1 - 1)), bgr_free, 1)
        cv2.putText(out, f"{inst.label} {inst.score:.2f}", (x0, max(10, y0 - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.4, bgr_free, 1, cv2.LINE_AA)
    return out
