"""COCO AP of a trained Mask R-CNN checkpoint on a held-out COCO dataset (pycocotools).

:func:`evaluate` runs the checkpoint over every image of the dataset (a progress bar
shows it), encodes each predicted mask as RLE, and scores boxes and masks with
pycocotools' ``COCOeval``: AP (IoU 0.50:0.95) and AP50, per the COCO protocol, which
wants low-score detections too, so the score threshold defaults to 0.05 here rather
than the run-time one. A model that finds nothing scores 0, not an error.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import replace
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.cocoeval import COCOeval
from tqdm import tqdm

from vinum_bt.perception.coco import EVAL_SPLITS, CocoInstances
from vinum_bt.perception.config import MaskRCNNConfig
from vinum_bt.perception.maskrcnn import MaskRCNNSegmenter

__all__ = ["evaluate", "predictions_as_coco"]


def predictions_as_coco(segmenter: MaskRCNNSegmenter, dataset: CocoInstances, progress: bool = True) -> list[dict]:
    """The segmenter's detections on every dataset image, as COCO result entries."""
    name_to_label = {name: i + 1 for i, name in enumerate(dataset.categories)}
    results = []
    for image_id in tqdm(dataset.image_ids, disable=not progress, unit="img", desc="evaluate"):
        for inst in segmenter.segment(dataset.read_rgb(image_id)):
            if inst.label not in name_to_label:
                continue
            rle = mask_utils.encode(np.asfortranarray(inst.mask.astype(np.uint8)))
            x0, y0, x1, y1 = inst.box
            results.append(
                {
                    "image_id": image_id,
                    "category_id": dataset.label_to_category(name_to_label[inst.label]),
                    "bbox": [x0, y0, x1 - x0, y1 - y0],
                    "segmentation": {"size": rle["size"], "counts": rle["counts"].decode("ascii")},
                    "score": inst.score,
                }
            )
    return results


def evaluate(coco: str | Path, config: MaskRCNNConfig, progress: bool = True) -> dict[str, dict[str, float]]:
    """``{"bbox": {"AP": .., "AP50": ..}, "segm": {...}}`` of ``config.checkpoint`` on ``coco``.

    ``config.score_threshold`` above 0.05 is lowered to 0.05 (the COCO protocol ranks
    detections; cutting them early only lowers AP).
    """
    dataset = CocoInstances(coco, EVAL_SPLITS)
    segmenter = MaskRCNNSegmenter(replace(config, score_threshold=min(config.score_threshold, 0.05), detections_per_img=max(config.detections_per_img, 100)))
    results = predictions_as_coco(segmenter, dataset, progress)
    scores: dict[str, dict[str, float]] = {}
    for kind in ("bbox", "segm"):
        if not results:
            scores[kind] = {"AP": 0.0, "AP50": 0.0}
            continue
        with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its tables
            # loadRes takes areas from boxes when there are boxes: give each kind its own field
            drop = "segmentation" if kind == "bbox" else "bbox"
            detections = dataset.coco.loadRes([{k: v for k, v in r.items() if k != drop} for r in results])
            runner = COCOeval(dataset.coco, detections, kind)
            runner.evaluate()
            runner.accumulate()
            runner.summarize()
        # stats[0] = AP@[.5:.95], stats[1] = AP@.5; -1 means no ground truth of that kind
        scores[kind] = {"AP": max(float(runner.stats[0]), 0.0), "AP50": max(float(runner.stats[1]), 0.0)}
    return scores
