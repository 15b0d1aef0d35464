"""Domain randomisation: every factor varies over its range, held-out conditions leave it, and the pixels follow."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from pycocotools.coco import COCO

from vinum_bt.cli import main
from vinum_bt.robot.profile import load_profile
from vinum_bt.robot.sim import build_sim_robot, load_scenario
from vinum_bt.robot.sim.labels import mask_of
from vinum_bt.robot.sim.randomise import CONDITIONS, TRAIN, Randomiser
from vinum_bt.types import Pose2D

pytestmark = pytest.mark.slow  # renders about 60 images


@pytest.fixture(scope="module")
def export(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("randomised")
    with contextlib.redirect_stderr(io.StringIO()):
        code = main(
            [
                "sim",
                "export-dataset",
                "--randomise",
                "--scenario",
                "default_row",
                "--scenario",
                "two_rows",
                "--images",
                "24",
                "--per-world",
                "2",
                "--valid",
                "2",
                "--held-out",
                "6",
                str(out),
            ]
        )
    assert code == 0
    return out


def _load(folder: Path) -> COCO:
    with contextlib.redirect_stdout(io.StringIO()):
        return COCO(str(folder / "annotations.json"))


def _infos(coco: COCO) -> list[dict]:
    return [img["vinum"] for img in coco.loadImgs(coco.getImgIds())]


def _images(folder: Path, coco: COCO) -> list[np.ndarray]:
    return [cv2.imread(str(folder / img["file_name"]))[:, :, ::-1] for img in coco.loadImgs(coco.getImgIds())]


def test_the_export_has_its_splits_and_both_cameras(export: Path) -> None:
    assert sorted(p.name for p in (export / "heldout").iterdir()) == sorted(CONDITIONS)
    train = _load(export / "train")
    assert len(train.getImgIds()) == 24 and len(_load(export / "valid").getImgIds()) == 2
    assert {(i["width"], i["height"]) for i in train.loadImgs(train.getImgIds())} == {(672, 376), (424, 240)}
    assert len(train.getAnnIds()) > 24  # trunks are annotated


def _spread(values, interval, share=0.5) -> bool:
    low, high = interval
    return all(low - 1e-9 <= v <= high + 1e-9 for v in values) and max(values) - min(values) >= share * (high - low)


def test_every_factor_varies_over_its_training_range(export: Path) -> None:
    infos = _infos(_load(export / "train"))
    for key, interval in (
        ("light", TRAIN.light),
        ("diameter", TRAIN.diameter),
        ("vine_spacing", TRAIN.vine_spacing),
        ("trunk_height", TRAIN.trunk_height),
        ("texture", TRAIN.texture),
        ("camera_dz", TRAIN.camera_dz),
        ("camera_dpitch", TRAIN.camera_dpitch),
    ):
        assert _spread([i[key] for i in infos], interval), key
    assert _spread([float(i["clutter"]) for i in infos], TRAIN.clutter)
    fog = [i["fog_density"] for i in infos]
    assert 0.0 in fog and _spread([f for f in fog if f > 0], TRAIN.fog_density, 0.3)
    assert {i["shadow"] for i in infos} == {True, False}
    greyness = [g for i in infos for g, _ in i["bark"]]
    assert min(greyness) < 0.1 and max(greyness) > 0.9  # brown to grey
    assert not any(0.4 < g < 0.65 for g in greyness)  # the unseen_bark gap stays unseen
    assert len({tuple(i["sun"]) for i in infos}) == len(infos)


def test_held_out_conditions_leave_the_training_ranges(export: Path) -> None:
    def infos(name):
        return _infos(_load(export / "heldout" / name))

    assert all(0.4 < g < 0.65 for i in infos("unseen_bark") for g, _ in i["bark"])
    assert min(i["clutter"] for i in infos("dense_clutter")) > TRAIN.clutter[1]
    assert min(i["fog_density"] for i in infos("fog")) > TRAIN.fog_density[1]
    assert max(i["light"] for i in infos("low_light")) < TRAIN.light[0]
    assert max(i["vine_spacing"] for i in infos("close_spacing")) < TRAIN.vine_spacing[0]


def test_the_images_follow_the_conditions(export: Path) -> None:
    def stats(folder):
        coco = _load(folder)
        images = _images(folder, coco)
        grey = [cv2.cvtColor(im, cv2.COLOR_RGB2GRAY).astype(float) for im in images]
        trunks = [len(coco.getAnnIds(imgIds=[i])) for i in coco.getImgIds()]
        return np.mean([g.mean() for g in grey]), np.mean([g.std() for g in grey]), np.mean(trunks)

    bright, contrast, trunks = stats(export / "train")
    dark = stats(export / "heldout" / "low_light")
    foggy = stats(export / "heldout" / "fog")
    close = stats(export / "heldout" / "close_spacing")
    assert dark[0] < 0.6 * bright
    assert foggy[0] > bright and foggy[1] < contrast  # washed out towards the fog colour
    assert close[2] > 1.3 * trunks  # more trunks in view


def test_sky_and_ground_colours_vary(export: Path) -> None:
    coco = _load(export / "train")
    tops = np.array([im[:3].reshape(-1, 3).mean(0) for im in _images(export / "train", coco)])
    bottoms = np.array([im[-3:].reshape(-1, 3).mean(0) for im in _images(export / "train", coco)])
    assert tops.std(0).max() > 10 and bottoms.std(0).max() > 10


def test_bark_shade_lean_and_clutter_show_in_the_frames() -> None:
    rng = np.random.default_rng(3)
    randomiser = Randomiser(CONDITIONS["dense_clutter"], rng)
    scenario, drawn = randomiser.scenario(load_scenario("default_row"))
    with build_sim_robot(scenario, load_profile("hyqreal"), seed=1, noise=False) as robot:
        saturation, greyness, tilts = [], [], []
        for _ in range(3):
            dressed = randomiser.dress(robot)
            robot.camera.shade = None  # the plain shade, no texture
            robot.place(Pose2D(1.5, -1.6, 0.3))
            frame = robot.frame()
            hsv = cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2HSV)
            for vine, (g, _) in enumerate(dressed["bark"]):
                mask = mask_of(frame.segmentation, "vine", vine)
                if mask.sum() > 400:
                    saturation.append(hsv[..., 1][mask].mean())
                    greyness.append(g)
                    ys, xs = np.nonzero(mask)
                    tilts.append(abs(np.polyfit(ys, xs, 1)[0]))
            stakes = mask_of(frame.segmentation, "stake").sum()
        assert drawn["clutter"] >= 14 and stakes > 2000
    # grey bark is less saturated than brown bark
    assert np.corrcoef(greyness, saturation)[0, 1] < -0.7
    # trunks lean: their masks' axes are not all the same slope
    assert np.std(tilts) > 0.02


def test_the_same_seed_gives_the_same_dataset(tmp_path: Path) -> None:
    for name in ("a", "b"):
        with contextlib.redirect_stderr(io.StringIO()):
            assert main(["sim", "export-dataset", "--randomise", "--profile", "aliengo", "--images", "2", "--seed", "5", str(tmp_path / name)]) == 0
    a, b = (json.loads((tmp_path / n / "train" / "annotations.json").read_text()) for n in ("a", "b"))
    assert a["images"] == b["images"] and a["annotations"] == b["annotations"]
