"""Training data from the simulator: COCO instance segmentation of trunks and balls.

:func:`export_dataset` places the robot at random poses along the scenario's rows
(random along-row position, lateral offset and heading around the row direction),
renders a frame with every camera fault on, and writes

* ``OUT/images/000000.png`` ... : the RGB images,
* ``OUT/annotations.json`` : COCO instances, one per visible trunk or ball, with its
  mask taken from pybullet's segmentation buffer (compressed RLE, as pycocotools
  writes it), its bounding box and area; categories ``trunk`` (1) and ``ball`` (2).

Objects covering fewer than ``min_area`` pixels are left out (a detector cannot be
asked to find them). A progress bar shows the rendering.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
from pycocotools import mask as mask_utils
from tqdm import tqdm

from vinum_bt.robot.sim.labels import KINDS, decode
from vinum_bt.robot.sim.layout import row_point
from vinum_bt.robot.sim.robot import SimRobot
from vinum_bt.types import Pose2D, RowSide

__all__ = ["export_dataset", "CATEGORIES"]

CATEGORIES = ({"id": 1, "name": "trunk", "supercategory": "vine"}, {"id": 2, "name": "ball", "supercategory": "target"})
_CATEGORY_OF_KIND = {"vine": 1, "ball": 2}


def _random_pose(robot: SimRobot, rng: np.random.Generator) -> Pose2D:
    sc = robot.scenario
    rows = sc.rows
    row = int(rng.integers(0, rows.count))
    s = float(rng.uniform(-2.0, (rows.vines - 1) * rows.vine_spacing))
    x, y, heading = row_point(sc, row, s)
    side = -1.0 if robot.profile.arm_side == RowSide.LEFT else 1.0
    offset = side * float(rng.uniform(0.5, 1.6))
    yaw = heading + float(rng.normal(0.0, 0.25))
    return Pose2D(x - offset * math.sin(heading), y + offset * math.cos(heading), yaw)


def export_dataset(robot: SimRobot, out: str | Path, images: int, *, seed: int = 0, min_area: int = 30, progress: bool = True) -> Path:
    """Write ``images`` rendered images and their COCO annotations under ``out``; returns the JSON path."""
    if images < 1:
        raise ValueError("images must be >= 1")
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    coco: dict = {
        "info": {"description": f"vinum_bt simulator: scenario {robot.scenario.name}, profile {robot.profile.name}", "version": "1"},
        "images": [],
        "annotations": [],
        "categories": list(CATEGORIES),
    }
    for image_id in tqdm(range(images), desc="rendering", disable=not progress, unit="img"):
        pose = _random_pose(robot, rng)
        frame = robot.camera.capture(pose, pose, float(image_id))
        name = f"images/{image_id:06d}.png"
        cv2.imwrite(str(out / name), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        h, w = frame.shape
        coco["images"].append({"id": image_id, "file_name": name, "width": w, "height": h})
        if frame.segmentation is None:
            raise RuntimeError("the simulated camera returned a frame without its segmentation")
        kinds, ids = decode(frame.segmentation)
        for kind, category in _CATEGORY_OF_KIND.items():
            of_kind = kinds == KINDS.index(kind)
            for obj_id in np.unique(ids[of_kind]):
                mask = of_kind & (ids == obj_id)
                area = int(mask.sum())
                if area < min_area:
                    continue
                rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
                rle["counts"] = rle["counts"].decode("ascii")
                x, y, bw, bh = (float(v) for v in mask_utils.toBbox(rle))
                coco["annotations"].append(
                    {
                        "id": len(coco["annotations"]) + 1,
                        "image_id": image_id,
                        "category_id": category,
                        "segmentation": rle,
                        "area": area,
                        "bbox": [x, y, bw, bh],
                        "iscrowd": 0,
                        "object_id": int(obj_id),
                    }
                )
    path = out / "annotations.json"
    path.write_text(json.dumps(coco))
    return path
