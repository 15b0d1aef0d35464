"""COCO-format instance data (what Roboflow exports and ``vinum sim export-dataset`` writes).

A dataset is a folder holding one COCO annotation file and the images it names. The
file is found as ``annotations.json``, ``_annotations.coco.json`` (Roboflow) or
``instances*.json``, in the folder itself or in a split subfolder (``train``,
``valid``/``val``, ``test``); image ``file_name`` entries are resolved against the
annotation file's folder, then its ``images/`` subfolder. Polygons, RLE and
uncompressed RLE segmentations all decode through pycocotools.

:class:`CocoInstances` yields plain numpy samples (RGB image, boxes ``xyxy``,
contiguous labels 1..N in category-id order, HxW masks); the training code wraps
them in tensors. A Roboflow export often carries a super-category as category 0 with
no annotations: categories without any annotation are kept, so class indices stay
the file's.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO

from vinum_bt.errors import Position, VinumError
from vinum_bt.perception.cococheck import check_coco
from vinum_bt.perception.imagefile import read_rgb

__all__ = ["CocoSample", "CocoInstances", "find_annotations", "TRAIN_SPLITS", "EVAL_SPLITS"]

TRAIN_SPLITS = ("train",)
EVAL_SPLITS = ("valid", "val", "test")
_NAMES = ("annotations.json", "_annotations.coco.json")


def find_annotations(path: str | Path, splits: tuple[str, ...] = ()) -> Path:
    """The COCO annotation file of a dataset folder (or the file itself), trying ``splits`` first."""
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_dir():
        raise VinumError(f"COCO dataset not found: {p}", where=Position(str(p)), hint="pass the folder holding the COCO annotation file and images")
    for folder in [p / s for s in splits] + [p]:
        for name in _NAMES:
            if (folder / name).is_file():
                return folder / name
        found = sorted(folder.glob("instances*.json")) if folder.is_dir() else []
        if found:
            return found[0]
    looked = ", ".join(str(p / s) for s in splits) + (", " if splits else "") + str(p)
    raise VinumError(f"no COCO annotation file in {looked}", where=Position(str(p)), hint=f"expected one of {', '.join(_NAMES)} or instances*.json")


@dataclass(frozen=True)
class CocoSample:
    """One image with its instances: ``masks`` is NxHxW uint8, ``boxes`` Nx4 float32 xyxy."""

    image_id: int
    rgb: np.ndarray
    boxes: np.ndarray
    labels: np.ndarray
    masks: np.ndarray


class CocoInstances:
    """Indexable COCO instance dataset; ``categories`` are names in label order (label 1 first)."""

    def __init__(self, path: str | Path, splits: tuple[str, ...] = ()) -> None:
        self.annotation_file = find_annotations(path, splits)
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints progress
                self.coco = COCO(str(self.annotation_file))
        except (ValueError, KeyError, TypeError, AssertionError, AttributeError, RecursionError) as exc:
            raise VinumError(f"{self.annotation_file}: not a COCO instance file ({type(exc).__name__}: {exc})", where=Position(str(self.annotation_file))) from None
        self.category_ids = sorted(self.coco.getCatIds())
        if not self.category_ids:
            raise VinumError(f"{self.annotation_file}: no categories", where=Position(str(self.annotation_file)), hint="a COCO file needs a 'categories' list")
        self.categories = [self.coco.cats[c]["name"] for c in self.category_ids]
        self._label_of = {c: i + 1 for i, c in enumerate(self.category_ids)}
        problems = check_coco(self.coco.dataset, str(self.annotation_file))
        if problems:
            raise VinumError(problems)
        self.image_ids = sorted(self.coco.getImgIds())
        self.root = self.annotation_file.parent

    def __len__(self) -> int:
        return len(self.image_ids)

    def label_to_category(self, label: int) -> int:
        """The COCO category id of a contiguous label (1..N)."""
        return self.category_ids[label - 1]

    def image_path(self, image_id: int) -> Path:
        """Where the image file of ``image_id`` is."""
        name = self.coco.imgs[image_id]["file_name"]
        for candidate in (self.root / name, self.root / "images" / name):
            if candidate.is_file():
                return candidate
        raise VinumError(f"{self.annotation_file}: image '{name}' (id {image_id}) not found next to it or in images/", where=Position(str(self.annotation_file)))

    def read_rgb(self, image_id: int) -> np.ndarray:
        """The RGB image of ``image_id`` (its size checked before it is decoded)."""
        return read_rgb(self.image_path(image_id))

    def __getitem__(self, index: int) -> CocoSample:
        image_id = self.image_ids[index]
        rgb = self.read_rgb(image_id)
        h, w = rgb.shape[:2]
        boxes, labels, masks = [], [], []
        for ann in self.coco.loadAnns(self.coco.getAnnIds(imgIds=[image_id], iscrowd=False)):
            if "segmentation" not in ann or not ann["segmentation"]:
                continue
            mask = self._decode(ann["segmentation"], h, w)
            ys, xs = np.nonzero(mask)
            if xs.size == 0:
                continue
            boxes.append([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
            labels.append(self._label_of[ann["category_id"]])
            masks.append(mask)
        return CocoSample(
            image_id=image_id,
            rgb=rgb,
            boxes=np.asarray(boxes, np.float32).reshape(-1, 4),
            labels=np.asarray(labels, np.int64),
            masks=np.asarray(masks, np.uint8).reshape(-1, h, w),
        )

    @staticmethod
    def _decode(segmentation: list | dict, h: int, w: int) -> np.ndarray:
        if isinstance(segmentation, list):
            rles = mask_utils.frPyObjects(segmentation, h, w)
            rle = mask_utils.merge(rles)
        elif isinstance(segmentation.get("counts"), list):
            rle = mask_utils.frPyObjects(segmentation, h, w)
        else:
            rle = segmentation
        return mask_utils.decode(rle).astype(np.uint8)
