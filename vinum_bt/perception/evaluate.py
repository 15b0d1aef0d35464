"""COCO AP of trunk segmenters on held-out COCO data, per condition (pycocotools).

:func:`score_segmenter` runs any :class:`~vinum_bt.perception.segmenter.Segmenter`
(a trained Mask R-CNN or a colour segmenter) over every image of a dataset (a
progress bar shows it), encodes each predicted mask as RLE, and scores boxes and
masks with pycocotools' ``COCOeval``: AP (IoU 0.50:0.95) and AP50, per the COCO
protocol, and AP50 of the small trunks (under 32 x 32 pixels, COCO's "small") and of
the larger ones apart (NaN where a dataset has none of that size). The protocol ranks
detections and wants low-score ones too, so a Mask R-CNN is run at score threshold
0.05 and up to 100 detections here (:func:`evaluation_segmenter`), not at its
run-time settings. A colour segmenter
scores every blob 1.0 (ties rank in image order). A segmenter that finds nothing
scores 0, not an error.

:func:`conditions` finds the parts of an export by ``vinum sim export-dataset
--randomise``: ``valid/`` (in-distribution) and ``heldout/NAME/`` (one held-out
condition each); a plain dataset folder is one part (its ``valid``/``val``/``test``
split when present). :func:`evaluate_conditions` scores several segmenters on each
and :func:`plot_conditions` draws mask AP50 per condition and segmenter.
"""

from __future__ import annotations

import contextlib
import io
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.cocoeval import COCOeval
from tqdm import tqdm

from vinum_bt.perception.coco import EVAL_SPLITS, CocoInstances
from vinum_bt.perception.config import MaskRCNNConfig
from vinum_bt.perception.segmenter import Segmenter

__all__ = ["predictions_as_coco", "score_segmenter", "evaluation_segmenter", "evaluate", "conditions", "evaluate_conditions", "plot_conditions", "IN_DISTRIBUTION"]

Scores = dict[str, dict[str, float]]
IN_DISTRIBUTION = "in-distribution"


def predictions_as_coco(segmenter: Segmenter, dataset: CocoInstances, progress: bool = True) -> list[dict]:
    """The segmenter's detections on every dataset image, as COCO result entries."""
    name_to_label = {name: i + 1 for i, name in enumerate(dataset.categories)}
    results = []
    for image_id in tqdm(dataset.image_ids, disable=not progress, unit="img", desc=f"evaluate {segmenter.name}"):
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


def score_segmenter(segmenter: Segmenter, dataset: CocoInstances, progress: bool = True, categories: tuple[str, ...] = ("trunk",)) -> Scores:
    """``{"bbox": {"AP": .., "AP50": ..}, "segm": {...}}`` of ``segmenter`` on ``dataset``.

    Only ``categories`` are scored (empty: all the dataset's), so a trunk segmenter
    is not charged for the balls of a mixed dataset.
    """
    results = predictions_as_coco(segmenter, dataset, progress)
    wanted = [dataset.category_ids[i] for i, name in enumerate(dataset.categories) if not categories or name in categories]
    areas = [a["area"] for a in dataset.coco.dataset["annotations"] if not a.get("iscrowd") and a["category_id"] in wanted]
    sizes = {"small": any(area < SMALL_AREA for area in areas), "larger": any(area >= SMALL_AREA for area in areas)}  # which sizes have ground truth
    scores: Scores = {}
    for kind in ("bbox", "segm"):
        if not results:
            scores[kind] = {"AP": 0.0, "AP50": 0.0, **{f"AP50_{size}": 0.0 if present else math.nan for size, present in sizes.items()}}
            continue
        with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints its tables
            # loadRes takes areas from boxes when there are boxes: give each kind its own field
            drop = "segmentation" if kind == "bbox" else "bbox"
            detections = dataset.coco.loadRes([{k: v for k, v in r.items() if k != drop} for r in results])
            runner = COCOeval(dataset.coco, detections, kind)
            runner.params.catIds = wanted
            runner.params.areaRng = [[0.0, 1e10], [0.0, SMALL_AREA], [SMALL_AREA, 1e10]]
            runner.params.areaRngLbl = ["all", "small", "larger"]
            runner.evaluate()
            runner.accumulate()
        precision = runner.eval["precision"]  # [IoU threshold, recall, category, area range, max detections]; -1: no ground truth
        scores[kind] = {"AP": _mean_precision(precision[:, :, :, 0, -1]), "AP50": _mean_precision(precision[0, :, :, 0, -1])}
        for index, size in ((1, "small"), (2, "larger")):
            scores[kind][f"AP50_{size}"] = _mean_precision(precision[0, :, :, index, -1]) if sizes[size] else math.nan
    return scores


SMALL_AREA = 32.0**2
"""COCO's small objects: under 32 x 32 pixels (a trunk several metres off, or mostly hidden)."""


def _mean_precision(precision: np.ndarray) -> float:
    """COCO's AP over the entries that have ground truth (as ``COCOeval.summarize``), 0 where none does."""
    valid = precision[precision > -1]
    return float(valid.mean()) if valid.size else 0.0


def evaluation_segmenter(config: MaskRCNNConfig, name: str = "maskrcnn") -> Segmenter:
    """The Mask R-CNN of ``config`` as the COCO protocol wants it: score >= 0.05, up to 100 detections."""
    from vinum_bt.perception.maskrcnn import MaskRCNNSegmenter

    return MaskRCNNSegmenter(replace(config, score_threshold=min(config.score_threshold, 0.05), detections_per_img=max(config.detections_per_img, 100)), name=name)


def evaluate(coco: str | Path, config: MaskRCNNConfig, progress: bool = True) -> Scores:
    """The COCO scores of the Mask R-CNN of ``config`` on the dataset ``coco`` (its eval split)."""
    return score_segmenter(evaluation_segmenter(config), CocoInstances(coco, EVAL_SPLITS), progress, categories=())


def conditions(root: str | Path) -> list[tuple[str, Path]]:
    """``(condition, dataset folder)`` of an export: valid/ and heldout/*/, or the folder itself."""
    root = Path(root)
    found = [(IN_DISTRIBUTION, root / "valid")] if (root / "valid").is_dir() else []
    held = root / "heldout"
    if held.is_dir():
        found += [(p.name, p) for p in sorted(held.iterdir()) if p.is_dir()]
    return found or [("all", root)]


def evaluate_conditions(root: str | Path, segmenters: list[Segmenter], progress: bool = True) -> dict[str, dict[str, Scores]]:
    """``{condition: {segmenter name: scores}}`` of every segmenter on every part of ``root``."""
    table: dict[str, dict[str, Scores]] = {}
    for name, folder in conditions(root):
        dataset = CocoInstances(folder, EVAL_SPLITS)
        table[name] = {s.name: score_segmenter(s, dataset, progress) for s in segmenters}
    return table


def plot_conditions(table: dict[str, dict[str, Scores]], path: str | Path, metric: str = "AP50") -> None:
    """A grouped bar chart of mask ``metric`` per condition (groups) and segmenter (bars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(table)
    segmenters = list(next(iter(table.values()))) if table else []
    fig, ax = plt.subplots(figsize=(1.4 * max(len(names), 3) + 1.5, 3.6))
    width = 0.8 / max(len(segmenters), 1)
    x = np.arange(len(names))
    for k, seg in enumerate(segmenters):
        values = [table[c][seg]["segm"][metric] for c in names]
        bars = ax.bar(x + (k - (len(segmenters) - 1) / 2) * width, values, width, label=seg)
        ax.bar_label(bars, fmt="%.2f", fontsize=7)
    ax.set_xticks(x, names, rotation=15)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(f"mask {metric}")
    ax.axhline(0.8, color="grey", lw=0.6, ls="--")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
