"""The COCO reader: Roboflow-style layouts, polygon masks, clear errors."""

import json

import cv2
import numpy as np
import pytest

from vinum_bt.errors import VinumError
from vinum_bt.perception.coco import EVAL_SPLITS, CocoInstances, find_annotations


def _roboflow_split(folder, name="_annotations.coco.json"):
    folder.mkdir(parents=True)
    cv2.imwrite(str(folder / "a.jpg"), np.full((40, 60, 3), 90, np.uint8))
    data = {
        "images": [{"id": 7, "file_name": "a.jpg", "width": 60, "height": 40}],
        # Roboflow puts a super-category with no annotations first
        "categories": [{"id": 0, "name": "vines"}, {"id": 1, "name": "trunk"}],
        "annotations": [{"id": 1, "image_id": 7, "category_id": 1, "segmentation": [[10, 5, 20, 5, 20, 35, 10, 35]], "bbox": [10, 5, 10, 30], "area": 300, "iscrowd": 0}],
    }
    (folder / name).write_text(json.dumps(data))


def test_roboflow_split_with_polygons(tmp_path):
    _roboflow_split(tmp_path / "valid")
    dataset = CocoInstances(tmp_path, EVAL_SPLITS)
    assert dataset.categories == ["vines", "trunk"] and len(dataset) == 1
    sample = dataset[0]
    assert sample.labels.tolist() == [2] and dataset.label_to_category(2) == 1
    x0, y0, x1, y1 = sample.boxes[0]
    assert (x0, y0) == (10, 5) and 20 <= x1 <= 21 and 35 <= y1 <= 36
    assert sample.masks[0, 20, 15] == 1 and sample.masks[0, 20, 30] == 0


def test_missing_dataset_and_missing_image_are_user_errors(tmp_path):
    with pytest.raises(VinumError, match="COCO dataset not found"):
        find_annotations(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(VinumError, match="no COCO annotation file"):
        find_annotations(tmp_path / "empty", ("train",))
    _roboflow_split(tmp_path / "train")
    (tmp_path / "train" / "a.jpg").unlink()
    with pytest.raises(VinumError, match="image 'a.jpg'"):
        CocoInstances(tmp_path, ("train",))[0]
