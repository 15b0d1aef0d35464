"""COCO AP per condition: hand-computed AP on a fixture, the export's parts found, the CLI's table and plot."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from pycocotools import mask as mask_utils

from vinum_bt.perception.coco import CocoInstances
from vinum_bt.perception.evaluate import IN_DISTRIBUTION, conditions, evaluate_conditions, plot_conditions, score_segmenter
from vinum_bt.perception.segmenter import Instance, box_of_mask

H, W = 60, 80


def _box_mask(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    mask = np.zeros((H, W), bool)
    mask[y0:y1, x0:x1] = True
    return mask


GROUND_TRUTH = {1: [(10, 5, 16, 50), (40, 5, 46, 50)], 2: [(20, 10, 28, 55)]}


def _write(folder: Path, truth=GROUND_TRUTH, ignored: frozenset = frozenset()) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    images, annotations = [], []
    for image_id, boxes in truth.items():
        name = f"{image_id}.png"
        cv2.imwrite(str(folder / name), np.full((H, W, 3), image_id, np.uint8))
        images.append({"id": image_id, "file_name": name, "width": W, "height": H})
        for box in boxes:
            rle = mask_utils.encode(np.asfortranarray(_box_mask(*box).astype(np.uint8)))
            rle["counts"] = rle["counts"].decode("ascii")
            x0, y0, x1, y1 = box
            annotations.append(
                {
                    "id": len(annotations) + 1,
                    "image_id": image_id,
                    "category_id": 1,
                    "segmentation": rle,
                    "bbox": [x0, y0, x1 - x0, y1 - y0],
                    "area": (x1 - x0) * (y1 - y0),
                    "iscrowd": int((image_id, box) in ignored),
                }
            )
    (folder / "annotations.json").write_text(json.dumps({"images": images, "annotations": annotations, "categories": [{"id": 1, "name": "trunk"}]}))
    return folder


class FixedSegmenter:
    """A segmenter answering fixed instances per image (told apart by their pixel value)."""

    name = "fixed"
    slow = False

    def __init__(self, answers: dict[int, list[tuple[tuple[int, int, int, int], float]]]) -> None:
        self.answers = answers

    def segment(self, rgb: np.ndarray) -> list[Instance]:
        out = []
        for box, score in self.answers.get(int(rgb[0, 0, 0]), []):
            mask = _box_mask(*box)
            out.append(Instance(mask=mask, box=box_of_mask(mask), score=score, label="trunk"))
        return out


def test_ap_matches_the_hand_computed_value(tmp_path):
    # image 1: one exact hit (0.9), one false positive (0.8), one trunk missed; image 2: one exact hit (0.7).
    # Ranked: TP, FP, TP of 3 trunks -> precision 1 up to recall 1/3, 2/3 up to recall 2/3, nothing beyond.
    # COCO's 101-point interpolation: recalls 0.00-0.33 (34 points) at 1, 0.34-0.66 (33) at 2/3.
    segmenter = FixedSegmenter({1: [((10, 5, 16, 50), 0.9), ((60, 5, 66, 50), 0.8)], 2: [((20, 10, 28, 55), 0.7)]})
    scores = score_segmenter(segmenter, CocoInstances(_write(tmp_path / "d")), progress=False)
    expected = (34 * 1.0 + 33 * 2.0 / 3.0) / 101
    for kind in ("segm", "bbox"):
        assert scores[kind]["AP50"] == pytest.approx(expected, abs=1e-6)
        assert scores[kind]["AP"] == pytest.approx(expected, abs=1e-6)  # exact masks: IoU 1 at every threshold


def test_a_half_overlapping_mask_counts_at_iou_050_only(tmp_path):
    # a 6x45 trunk found as a 6x45 box shifted 2 px: IoU = 4*45 / (8*45) = 0.5 -> a hit at 0.50, a miss above
    segmenter = FixedSegmenter({1: [((12, 5, 18, 50), 0.9), ((40, 5, 46, 50), 0.8)], 2: [((20, 10, 28, 55), 0.7)]})
    scores = score_segmenter(segmenter, CocoInstances(_write(tmp_path / "d")), progress=False)
    assert scores["segm"]["AP50"] == pytest.approx(1.0)
    # above 0.50 (nine thresholds) the ranking is FP, TP, TP: precision 2/3 up to recall 2/3 (67 points)
    above = 67 * (2.0 / 3.0) / 101
    assert scores["segm"]["AP"] == pytest.approx((1.0 + 9 * above) / 10, abs=1e-6)


def test_an_ignore_region_neither_counts_found_nor_missed(tmp_path):
    # the export marks trunks the fog hides as iscrowd: image 1's second trunk here
    dataset = CocoInstances(_write(tmp_path / "d", ignored=frozenset({(1, (40, 5, 46, 50))})))
    found_too = FixedSegmenter({1: [((10, 5, 16, 50), 0.9), ((40, 5, 46, 50), 0.95)], 2: [((20, 10, 28, 55), 0.7)]})
    not_found = FixedSegmenter({1: [((10, 5, 16, 50), 0.9)], 2: [((20, 10, 28, 55), 0.7)]})
    for segmenter in (found_too, not_found):
        assert score_segmenter(segmenter, dataset, progress=False)["segm"]["AP50"] == pytest.approx(1.0)
    # without the mark, the same answers score a miss (recall 2/3)
    plain = CocoInstances(_write(tmp_path / "p"))
    assert score_segmenter(not_found, plain, progress=False)["segm"]["AP50"] == pytest.approx(67 / 101, abs=1e-6)


def test_nothing_found_scores_zero(tmp_path):
    scores = score_segmenter(FixedSegmenter({}), CocoInstances(_write(tmp_path / "d")), progress=False)
    nothing = {"AP": 0.0, "AP50": 0.0, "AP50_small": 0.0}
    for kind in ("bbox", "segm"):
        assert {k: v for k, v in scores[kind].items() if k != "AP50_larger"} == nothing
        assert math.isnan(scores[kind]["AP50_larger"])  # the fixture's trunks are all small: nothing to score


def test_small_and_larger_trunks_are_scored_apart(tmp_path):
    # image 1: a small trunk (6 x 45 = 270 px) and a larger one (30 x 45 = 1350 px, over 32 x 32); only the larger is found
    # (one exact hit): the larger trunks score 1, the small ones 0, and all of them together the hit at recall 1/2
    dataset = CocoInstances(_write(tmp_path / "d", {1: [(10, 5, 16, 50), (40, 5, 70, 50)]}))
    scores = score_segmenter(FixedSegmenter({1: [((40, 5, 70, 50), 0.9)]}), dataset, progress=False)
    for kind in ("bbox", "segm"):
        assert scores[kind]["AP50_larger"] == pytest.approx(1.0)
        assert scores[kind]["AP50_small"] == pytest.approx(0.0)
        assert scores[kind]["AP50"] == pytest.approx(51 / 101, abs=1e-6)  # recalls 0.00-0.50 at precision 1


def test_conditions_are_found_and_scored_per_segmenter(tmp_path):
    _write(tmp_path / "valid")
    _write(tmp_path / "heldout" / "fog", {1: GROUND_TRUTH[1]})
    _write(tmp_path / "heldout" / "low_light", {2: GROUND_TRUTH[2]})
    assert [name for name, _ in conditions(tmp_path)] == [IN_DISTRIBUTION, "fog", "low_light"]
    assert conditions(tmp_path / "valid") == [("all", tmp_path / "valid")]
    perfect = FixedSegmenter({k: [(b, 0.9) for b in boxes] for k, boxes in GROUND_TRUTH.items()})
    table = evaluate_conditions(tmp_path, [perfect], progress=False)
    assert set(table) == {IN_DISTRIBUTION, "fog", "low_light"}
    assert all(row["fixed"]["segm"]["AP50"] == pytest.approx(1.0) for row in table.values())
    plot_conditions(table, tmp_path / "ap.png")
    assert (tmp_path / "ap.png").stat().st_size > 5000


def test_cli_eval_prints_only_its_table(tmp_path):
    """`vinum detector eval` on an export: one row per condition and segmenter, no start-up noise."""
    torch = pytest.importorskip("torch")
    from vinum_bt.perception.maskrcnn import build_model, save_checkpoint

    _write(tmp_path / "data" / "valid")
    _write(tmp_path / "data" / "heldout" / "fog")
    model = build_model("mobilenet_v3_lite", 2, min_size=64, max_size=96)
    save_checkpoint(tmp_path / "m.pt", model, "mobilenet_v3_lite", ["trunk"])
    del torch
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "vinum_bt",
            "detector",
            "eval",
            "--coco",
            str(tmp_path / "data"),
            "--checkpoint",
            str(tmp_path / "m.pt"),
            "--device",
            "cpu",
            "--threads",
            "1",
            "--quiet",
            "--compare",
            "bark",
            "--plot",
            str(tmp_path / "ap.png"),
            "--json",
            str(tmp_path / "ap.json"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0].split() == ["condition", "segmenter", "mask", "AP", "AP50", "small", "larger", "box", "AP", "AP50"]
    assert [line.split()[:2] for line in lines[1:5]] == [[IN_DISTRIBUTION, "maskrcnn"], [IN_DISTRIBUTION, "bark"], ["fog", "maskrcnn"], ["fog", "bark"]]
    assert lines[5].startswith("small / larger: mask AP50 of the trunks under / at least 32 x 32 pixels")
    assert lines[6:] == [f"plot: {tmp_path / 'ap.png'}"]
    assert "pybullet" not in run.stdout + run.stderr
    assert set(json.loads((tmp_path / "ap.json").read_text())) == {IN_DISTRIBUTION, "fog"}
