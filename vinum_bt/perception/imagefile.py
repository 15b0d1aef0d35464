"""Reading a user's image file, refusing what no camera makes before decoding it.

:func:`read_rgb` is how ``vinum detector predict`` and the COCO reader open an image:
the size in the PNG or JPEG header is checked first (a 200-byte PNG may claim
60000 x 60000 pixels, which OpenCV would try to allocate), then OpenCV decodes it;
every failure is a positioned :class:`~vinum_bt.errors.VinumError`.
"""

from __future__ import annotations

import struct
from pathlib import Path

import cv2
import numpy as np

from vinum_bt.errors import Position, VinumError

__all__ = ["MAX_IMAGE_SIDE", "header_size", "read_rgb"]

MAX_IMAGE_SIDE = 8192
"""The longest image side read (pixels): above any camera on a field robot (docs/inputs.md)."""

_PNG = b"\x89PNG\r\n\x1a\n"
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def header_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` from a PNG or JPEG header, or None for another format."""
    if data.startswith(_PNG) and len(data) >= 24 and data[12:16] == b"IHDR":
        return struct.unpack(">II", data[16:24])
    if data.startswith(b"\xff\xd8"):
        i = 2
        while i + 9 <= len(data) and data[i] == 0xFF:
            marker, length = data[i + 1], struct.unpack(">H", data[i + 2 : i + 4])[0]
            if marker in _JPEG_SOF:
                height, width = struct.unpack(">HH", data[i + 5 : i + 9])
                return width, height
            i += 2 + length
    return None


def read_rgb(path: str | Path) -> np.ndarray:
    """The RGB image at ``path``; missing, oversized or undecodable files are a VinumError."""
    p = Path(path)
    where = Position(str(p))
    try:
        with p.open("rb") as f:
            head = f.read(64 * 1024)
    except FileNotFoundError:
        raise VinumError(f"image not found: {p}", where=where, hint="check the path") from None
    except OSError as exc:
        raise VinumError(f"cannot read image {p}: {exc.strerror or exc}", where=where) from None
    size = header_size(head)
    if size is not None and (max(size) > MAX_IMAGE_SIDE or min(size) < 1):
        raise VinumError(
            f"image {p} claims {size[0]} x {size[1]} pixels; at most {MAX_IMAGE_SIDE} a side", where=where, hint="a camera image is far smaller: the file is damaged or not a photo"
        )
    try:
        bgr = cv2.imread(str(p), cv2.IMREAD_COLOR)
    except cv2.error as exc:
        raise VinumError(f"cannot decode image {p}: {str(exc).strip().splitlines()[-1][:120]}", where=where) from None
    if bgr is None:
        raise VinumError(f"cannot read image {p}", where=where, hint="pass a PNG or JPEG file")
    if max(bgr.shape[:2]) > MAX_IMAGE_SIDE:
        raise VinumError(f"image {p} is {bgr.shape[1]} x {bgr.shape[0]} pixels; at most {MAX_IMAGE_SIDE} a side", where=where)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
