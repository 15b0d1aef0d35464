"""The simulator's ground-truth segmentation encoding, readable without pybullet.

Frames from the simulator carry ``RGBDFrame.segmentation``: an HxW int32 image where
each pixel holds ``kind * 65536 + (id + 1)``, with ``kind`` an index into
:data:`KINDS` and ``id`` the object's id within its kind (the vine id of
``SimRobot.scoring``), and 0 for the sky. :func:`decode` splits it back; dataset
export and tests use it, perception at run time never does.
"""

from __future__ import annotations

import numpy as np

__all__ = ["KINDS", "encode", "decode", "mask_of"]

KINDS: tuple[str, ...] = ("background", "ground", "vine", "ball", "post", "stake", "wire", "robot")


def encode(kind: str, obj_id: int = -1) -> int:
    """The segmentation value of object ``obj_id`` of ``kind``."""
    return KINDS.index(kind) * 65536 + (obj_id + 1)


def decode(seg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(kinds, ids)``: the kind index and the object id (-1 where none) of every pixel."""
    seg = np.asarray(seg, dtype=np.int64)
    return (seg // 65536).astype(np.uint8), (seg % 65536 - 1).astype(np.int32)


def mask_of(seg: np.ndarray, kind: str, obj_id: int | None = None) -> np.ndarray:
    """Boolean mask of every pixel of ``kind`` (and of object ``obj_id`` when given)."""
    kinds, ids = decode(seg)
    mask = kinds == KINDS.index(kind)
    return mask if obj_id is None else mask & (ids == obj_id)
