"""Checking a COCO instance file before training or evaluating on it.

pycocotools reads almost anything and fails later, deep in training (or trains on
nonsense and exits 0): :func:`check_coco` looks at the parsed file first and returns a
:class:`~vinum_bt.errors.Diagnostic` per problem: images without an integer id, a
file name or a sane size; annotations naming a missing image or an unknown category;
boxes with negative or non-finite sizes; polygons that are not lists of finite
coordinates; RLE masks whose counts are garbage or do not cover the image. The
positions name the file and the entry (JSON keeps no line numbers).
"""

from __future__ import annotations

import math
from typing import Any

from vinum_bt.errors import Diagnostic, Position
from vinum_bt.perception.imagefile import MAX_IMAGE_SIDE

__all__ = ["check_coco", "MAX_PROBLEMS"]

MAX_PROBLEMS = 20
"""Problems listed one per line; more are summed up in one last line."""


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _whole(value: Any, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _rle_problem(segmentation: dict, size: tuple[int, int] | None) -> str:
    counts, rle_size = segmentation.get("counts"), segmentation.get("size")
    if not (isinstance(rle_size, list) and len(rle_size) == 2 and all(_whole(v, 1, MAX_IMAGE_SIDE) for v in rle_size)):
        return f"RLE size must be [height, width], got {str(rle_size)[:40]}"
    if size is not None and tuple(rle_size) != size:
        return f"RLE size {rle_size} is not the image's [{size[0]}, {size[1]}]"
    if isinstance(counts, list):
        if not all(_whole(c, 0, rle_size[0] * rle_size[1]) for c in counts) or sum(counts) != rle_size[0] * rle_size[1]:
            return "uncompressed RLE counts must be whole numbers >= 0 adding up to height x width"
        return ""
    if not isinstance(counts, str) or not counts or any(not 48 <= ord(ch) <= 111 for ch in counts):
        return "compressed RLE counts must be a string of COCO's RLE characters ('0' to 'o')"
    total = 0
    for run in _decode_counts(counts):
        if run < 0:
            return "compressed RLE counts decode to a negative run"
        total += run
    if total != rle_size[0] * rle_size[1]:
        return f"compressed RLE counts cover {total} pixels, not height x width = {rle_size[0] * rle_size[1]}"
    return ""


def _decode_counts(text: str) -> list[int]:
    """COCO's compressed RLE string -> run lengths (pycocotools' rleFrString, in Python)."""
    runs: list[int] = []
    p = 0
    while p < len(text):
        x, k, more = 0, 0, True
        while more and p < len(text):
            c = ord(text[p]) - 48
            x |= (c & 0x1F) << (5 * k)
            more = bool(c & 0x20)
            p += 1
            k += 1
            if not more and (c & 0x10):
                x |= -1 << (5 * k)
        if len(runs) > 2:
            x += runs[-2]
        runs.append(x)
    return runs


def _segmentation_problem(segmentation: Any, size: tuple[int, int] | None) -> str:
    if isinstance(segmentation, dict):
        return _rle_problem(segmentation, size)
    if isinstance(segmentation, list):
        for polygon in segmentation:
            if not (isinstance(polygon, list) and len(polygon) >= 6 and len(polygon) % 2 == 0 and all(_number(v) for v in polygon)):
                return "each polygon must be a list of at least 3 finite x, y pairs"
        return ""
    return f"segmentation must be polygons or an RLE mapping, got {type(segmentation).__name__}"


def check_coco(dataset: Any, path: str) -> list[Diagnostic]:
    """Every problem of a parsed COCO instance file (``[]`` when it is sound)."""
    where = Position(path)
    problems: list[Diagnostic] = []

    def bad(message: str, hint: str = "") -> None:
        problems.append(Diagnostic(where, message, hint))

    if not isinstance(dataset, dict):
        return [Diagnostic(where, "a COCO file must be a JSON object with images, annotations and categories")]
    images, annotations, categories = dataset.get("images", []), dataset.get("annotations", []), dataset.get("categories", [])
    for key, value in (("images", images), ("annotations", annotations), ("categories", categories)):
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            bad(f"'{key}' must be a list of objects")
    if problems:
        return problems
    category_ids = {c.get("id") for c in categories}
    sizes: dict[Any, tuple[int, int] | None] = {}
    for i, image in enumerate(images):
        image_id, name = image.get("id"), image.get("file_name")
        if not _whole(image_id, 0, 2**62) or not isinstance(name, str) or not name:
            bad(f"images[{i}] needs an integer 'id' and a 'file_name'")
            continue
        w, h = image.get("width"), image.get("height")
        if (w is not None or h is not None) and not (_whole(w, 1, MAX_IMAGE_SIDE) and _whole(h, 1, MAX_IMAGE_SIDE)):
            bad(f"images[{i}] (id {image_id}): width and height must be 1-{MAX_IMAGE_SIDE}, got {str(w)[:20]} x {str(h)[:20]}")
            continue
        sizes[image_id] = (h, w) if w is not None else None
    for i, ann in enumerate(annotations):
        label = f"annotations[{i}] (id {str(ann.get('id'))[:20]})"
        if not _whole(ann.get("image_id"), 0, 2**62) or ann.get("image_id") not in sizes:
            bad(f"{label} names image {str(ann.get('image_id'))[:20]}, which is not in 'images'")
            continue
        if not _whole(ann.get("category_id"), 0, 2**62) or ann.get("category_id") not in category_ids:
            bad(f"{label} has category {str(ann.get('category_id'))[:20]}, which is not in 'categories'", f"categories: {', '.join(str(c) for c in sorted(category_ids, key=str))}")
        bbox = ann.get("bbox")
        if bbox is not None and not (isinstance(bbox, list) and len(bbox) == 4 and all(_number(v) for v in bbox) and bbox[2] >= 0 and bbox[3] >= 0):
            bad(f"{label}: bbox must be [x, y, width, height] with finite numbers and width, height >= 0, got {str(bbox)[:60]}")
        if "segmentation" in ann and ann["segmentation"]:
            problem = _segmentation_problem(ann["segmentation"], sizes[ann["image_id"]])
            if problem:
                bad(f"{label}: {problem}")
    if len(problems) > MAX_PROBLEMS:
        more = len(problems) - MAX_PROBLEMS
        problems = problems[:MAX_PROBLEMS] + [Diagnostic(where, f"... and {more} more problems like these")]
    return problems
