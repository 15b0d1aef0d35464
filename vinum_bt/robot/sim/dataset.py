"""Training data from the simulator: COCO instance segmentation of trunks and balls.

Two ways to make it, both writing ``OUT/images/000000.png ...`` and
``OUT/annotations.json`` (COCO instances, one per visible trunk or ball, the mask
from pybullet's segmentation buffer as compressed RLE, its box and area; categories
``trunk`` (1) and ``ball`` (2)):

:func:`export_dataset`
    one robot in its scenario, stood at random poses along the rows (random
    along-row position, lateral offset and heading) with :meth:`SimRobot.place`, each
    image taken through the robot port's ``frame()``, so every camera fault and a
    scenario's fog patches (``faults:``) are drawn as a mission would see them;
:func:`export_randomised`
    domain-randomised worlds (:mod:`vinum_bt.robot.sim.randomise`) built around
    the given scenarios and robot profiles in turn, a fresh world every
    ``per_world`` images; ``condition`` picks the training ranges or one held-out
    condition. Each COCO image records what was drawn for it under ``vinum``.

Objects covering fewer than ``min_area`` pixels are left out (a detector cannot be
asked to find them). A trunk or ball the fog has faded to under ``MIN_CONTRAST`` of
its contrast (``exp(-density * z)`` at its median depth, the camera's fog model) is
kept as an ignore region (``iscrowd: 1``, COCO's "don't care"): the segmentation
buffer still holds it, but no camera sees it, so finding it is neither credited nor
penalised in evaluation and training leaves it out. Each annotation records that
``contrast``. A progress bar shows the rendering.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from pycocotools import mask as mask_utils
from tqdm import tqdm

from vinum_bt.robot.interface import RGBDFrame
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.robot.sim.labels import KINDS, decode
from vinum_bt.robot.sim.layout import row_point
from vinum_bt.robot.sim.scenario import Scenario
from vinum_bt.types import Pose2D, RowSide

__all__ = ["export_dataset", "export_randomised", "randomised_splits", "CocoWriter", "CATEGORIES", "MIN_CONTRAST", "DATASET_VERSION"]

CATEGORIES = ({"id": 1, "name": "trunk", "supercategory": "vine"}, {"id": 2, "name": "ball", "supercategory": "target"})
_CATEGORY_OF_KIND = {"vine": 1, "ball": 2}
MIN_CONTRAST = 0.1
"""The share of an object's contrast the fog must leave for it to count as visible."""
DATASET_VERSION = "2"
"""Written to ``info.version``; 2: fog-hidden objects are ignore regions."""


def _random_pose(robot: Any, rng: np.random.Generator) -> Pose2D:
    sc = robot.scenario
    rows = sc.rows
    row = int(rng.integers(0, rows.count))
    s = float(rng.uniform(-2.0, (rows.vines - 1) * rows.vine_spacing))
    x, y, heading = row_point(sc, row, s)
    side = -1.0 if robot.profile.arm_side == RowSide.LEFT else 1.0
    offset = side * float(rng.uniform(0.5, 1.6))
    yaw = heading + float(rng.normal(0.0, 0.25))
    return Pose2D(x - offset * math.sin(heading), y + offset * math.cos(heading), yaw)


class CocoWriter:
    """Accumulates rendered frames as COCO images and instances under ``out``."""

    def __init__(self, out: str | Path, description: str, min_area: int = 30) -> None:
        self.out = Path(out)
        (self.out / "images").mkdir(parents=True, exist_ok=True)
        self.min_area = min_area
        self.coco: dict[str, Any] = {"info": {"description": description, "version": DATASET_VERSION}, "images": [], "annotations": [], "categories": list(CATEGORIES)}

    def add(self, frame: RGBDFrame, **info: Any) -> None:
        """Write ``frame``'s image and annotate its trunks and balls; ``info`` goes to ``images[].vinum``.

        ``info["fog_density"]`` (per metre, 0 when absent) is the fog the frame was drawn in.
        """
        image_id = len(self.coco["images"])
        name = f"images/{image_id:06d}.png"
        cv2.imwrite(str(self.out / name), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
        h, w = frame.shape
        entry: dict[str, Any] = {"id": image_id, "file_name": name, "width": w, "height": h}
        if info:
            entry["vinum"] = info
        self.coco["images"].append(entry)
        if frame.segmentation is None:
            raise RuntimeError("the simulated camera returned a frame without its segmentation")
        kinds, ids = decode(frame.segmentation)
        fog = float(info.get("fog_density", 0.0))
        for kind, category in _CATEGORY_OF_KIND.items():
            of_kind = kinds == KINDS.index(kind)
            for obj_id in np.unique(ids[of_kind]):
                mask = of_kind & (ids == obj_id)
                area = int(mask.sum())
                if area < self.min_area:
                    continue
                contrast = _contrast(frame.depth[mask], fog)
                rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
                rle["counts"] = rle["counts"].decode("ascii")
                x, y, bw, bh = (float(v) for v in mask_utils.toBbox(rle))
                self.coco["annotations"].append(
                    {
                        "id": len(self.coco["annotations"]) + 1,
                        "image_id": image_id,
                        "category_id": category,
                        "segmentation": rle,
                        "area": area,
                        "bbox": [x, y, bw, bh],
                        "iscrowd": int(contrast < MIN_CONTRAST),
                        "object_id": int(obj_id),
                        "contrast": round(contrast, 4),
                    }
                )

    def write(self) -> Path:
        """Write ``annotations.json``; returns its path."""
        path = self.out / "annotations.json"
        path.write_text(json.dumps(self.coco))
        return path


def _contrast(depths: np.ndarray, fog_density: float) -> float:
    """The share of an object's contrast left by fog of ``fog_density`` at the median of its valid ``depths``.

    With no valid depth in fog (beyond the camera's range, or every pixel dropped) it counts as hidden.
    """
    if fog_density <= 0:
        return 1.0
    valid = depths[np.isfinite(depths)]
    return math.exp(-fog_density * float(np.median(valid))) if valid.size else 0.0


def _take(robot: Any, pose: Pose2D) -> RGBDFrame:
    robot.place(pose)
    frame = robot.frame()
    if frame is None:
        raise RuntimeError("the simulated camera returned no frame")
    return frame


def export_dataset(robots: Any, out: str | Path, images: int, *, seed: int = 0, min_area: int = 30, progress: bool = True) -> Path:
    """Write ``images`` images and their COCO annotations under ``out``.

    ``robots`` is one simulated robot or a list of them (several scenarios in one
    dataset): images are taken from each in turn.
    """
    if images < 1:
        raise ValueError("images must be >= 1")
    robots = list(robots) if isinstance(robots, (list, tuple)) else [robots]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 99]))
    names = ", ".join(f"{r.scenario.name}/{r.profile.name}" for r in robots)
    writer = CocoWriter(out, f"vinum_bt simulator: {names}", min_area)
    for i in tqdm(range(images), desc="rendering", disable=not progress, unit="img"):
        robot = robots[i % len(robots)]
        writer.add(_take(robot, _random_pose(robot, rng)), scenario=robot.scenario.name, profile=robot.profile.name, fog_density=robot.scenario.fog.density)
    return writer.write()


def export_randomised(
    out: str | Path,
    images: int,
    scenarios: Sequence[Scenario],
    profiles: Sequence[RobotProfile],
    *,
    condition: str = "train",
    seed: int = 0,
    per_world: int = 4,
    min_area: int = 30,
    progress: bool = True,
) -> Path:
    """Write ``images`` domain-randomised images (training ranges, or held-out ``condition``) under ``out``.

    Worlds cycle through ``scenarios`` and ``profiles`` (both robots' cameras when
    given both); the same seed gives the same images.
    """
    from vinum_bt.robot.sim import build_sim_robot
    from vinum_bt.robot.sim.randomise import CONDITIONS, TRAIN, Randomiser

    if images < 1 or per_world < 1 or not scenarios or not profiles:
        raise ValueError("need images >= 1, per_world >= 1, a scenario and a profile")
    ranges = TRAIN if condition == "train" else CONDITIONS[condition]
    rng = np.random.default_rng(np.random.SeedSequence([seed, 4711, sum(map(ord, condition))]))
    randomiser = Randomiser(ranges, rng)
    names = ", ".join(s.name for s in scenarios)
    writer = CocoWriter(out, f"vinum_bt simulator, randomised ({condition}): scenarios {names}; profiles {', '.join(p.name for p in profiles)}", min_area)
    bar = tqdm(total=images, desc=f"rendering {condition}", disable=not progress, unit="img")
    world = 0
    while len(writer.coco["images"]) < images:
        base, profile = scenarios[world % len(scenarios)], profiles[(world // len(scenarios)) % len(profiles)]
        scenario, drawn = randomiser.scenario(base)
        randomiser.new_world()
        with build_sim_robot(scenario, profile, seed=int(rng.integers(0, 2**31))) as robot:
            for _ in range(min(per_world, images - len(writer.coco["images"]))):
                dressed = randomiser.dress(robot)
                frame = _take(robot, _random_pose(robot, rng))
                writer.add(frame, condition=condition, scenario=base.name, profile=profile.name, world=world, **drawn, **dressed)
                bar.update(1)
        world += 1
    bar.close()
    return writer.write()


def randomised_splits(
    out: str | Path,
    scenarios: Sequence[str | Path],
    profiles: Sequence[str | Path],
    images: int,
    *,
    valid: int = 0,
    held_out: int = 0,
    seed: int = 0,
    per_world: int = 4,
    progress: bool = True,
) -> list[tuple[Path, int]]:
    """``OUT/train`` (``images``), ``OUT/valid`` (``valid``, other seeds) and
    ``OUT/heldout/CONDITION`` (``held_out`` each); returns (annotation file, count) pairs."""
    from vinum_bt.robot.profile import load_profile
    from vinum_bt.robot.sim.randomise import CONDITIONS
    from vinum_bt.robot.sim.scenario import load_scenario

    loaded = [load_scenario(s) for s in scenarios]
    robots = [load_profile(p) for p in profiles]
    out = Path(out)
    jobs = [("train", out / "train", images, seed), ("train", out / "valid", valid, seed + 1_000_003)]
    jobs += [(name, out / "heldout" / name, held_out, seed + 2_000_003) for name in CONDITIONS]
    written = []
    for condition, folder, count, split_seed in jobs:
        if count > 0:
            written.append((export_randomised(folder, count, loaded, robots, condition=condition, seed=split_seed, per_world=per_world, progress=progress), count))
    return written
