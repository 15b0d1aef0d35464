"""Dataset export: a COCO file pycocotools loads, with masks equal to the segmentation buffer."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import cv2
import numpy as np
from pycocotools.coco import COCO

from vinum_bt.cli import main
from vinum_bt.perception.coco import CocoInstances
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.dataset import MIN_CONTRAST, export_dataset

REPO = Path(__file__).resolve().parent.parent


def test_export_writes_coco_that_pycocotools_loads(tmp_path: Path) -> None:
    with make_sim_robot(REPO / "config/scenarios/default_row.yaml", REPO / "config/robots/aliengo.yaml", seed=1) as robot:
        path = export_dataset(robot, tmp_path, 3, seed=1, progress=False)
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(str(path))
    assert {c["name"] for c in coco.loadCats(coco.getCatIds())} == {"trunk", "ball"}
    assert len(coco.getImgIds()) == 3
    trunks = coco.getAnnIds(catIds=coco.getCatIds(catNms=["trunk"]))
    assert len(trunks) >= 3
    for ann in coco.loadAnns(trunks):
        img = coco.loadImgs(ann["image_id"])[0]
        rgb = cv2.imread(str(tmp_path / img["file_name"]))
        assert rgb.shape[:2] == (img["height"], img["width"])
        mask = coco.annToMask(ann)
        assert mask.sum() == ann["area"] >= 30
        x, y, w, h = ann["bbox"]
        ys, xs = np.nonzero(mask)
        assert xs.min() == x and ys.min() == y and xs.max() + 1 == x + w and ys.max() + 1 == y + h


def test_masks_are_the_segmentation_buffer(tmp_path: Path) -> None:
    with make_sim_robot(REPO / "config/scenarios/lab_red_balls.yaml", REPO / "config/robots/aliengo.yaml", seed=0) as robot:
        path = export_dataset(robot, tmp_path, 2, seed=5, progress=False)
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(str(path))
    balls = coco.loadAnns(coco.getAnnIds(catIds=coco.getCatIds(catNms=["ball"])))
    assert balls, "the lab scenario's balls must be annotated"
    for ann in balls:
        img = cv2.imread(str(tmp_path / coco.loadImgs(ann["image_id"])[0]["file_name"]))[:, :, ::-1]
        mask = coco.annToMask(ann).astype(bool)
        # inside the mask the image is ball-red, so the mask follows the object
        r, g, b = img[mask].astype(float).mean(0)
        assert r > 120 and g < 80 and b < 80


def test_cli_export_dataset(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    with contextlib.redirect_stderr(io.StringIO()):
        code = main(["sim", "export-dataset", "--scenario", str(REPO / "config/scenarios/false_positives.yaml"), "--images", "2", str(out)])
    assert code == 0
    assert (out / "annotations.json").is_file() and len(list((out / "images").glob("*.png"))) == 2


def test_cli_show_writes_plots(tmp_path: Path) -> None:
    top, frame = tmp_path / "top.png", tmp_path / "frame.png"
    assert main(["sim", "show", "--scenario", str(REPO / "config/scenarios/two_rows.yaml"), "-o", str(top), "--frame", str(frame)]) == 0
    assert top.stat().st_size > 10_000
    img = cv2.imread(str(frame))
    assert img.shape[1] == 2 * 672  # colour | depth side by side at the ZED's resolution


def test_cli_bad_scenario_is_a_positioned_error(capsys) -> None:
    bad = Path(__file__).parent / "fixtures" / "sim" / "bad_scenario.yaml"
    assert main(["sim", "show", "--scenario", str(bad), "-o", "unused.png"]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:4:10: error: rows.count must be >= 1" in err and "Traceback" not in err


FOGGY_PATCH = """name: patchy
rows: {vines: 6, vine_spacing: 0.8}
faults:
  - {kind: fog, region: [-20.0, -20.0, 20.0, 20.0], density: 2.0, dropout: 1.0}
"""


def test_export_and_show_work_on_a_scenario_with_faults_and_draw_its_fog_patches(tmp_path: Path) -> None:
    foggy = tmp_path / "patchy.yaml"
    foggy.write_text(FOGGY_PATCH)
    clear = tmp_path / "clear.yaml"
    clear.write_text(FOGGY_PATCH.split("faults:")[0])
    assert main(["sim", "show", "--scenario", str(foggy), "-o", str(tmp_path / "top.png"), "--frame", str(tmp_path / "f.png")]) == 0
    with contextlib.redirect_stderr(io.StringIO()):
        assert main(["sim", "export-dataset", "--scenario", str(foggy), "--images", "3", str(tmp_path / "fog")]) == 0
        assert main(["sim", "export-dataset", "--scenario", str(clear), "--images", "3", str(tmp_path / "clear")]) == 0
    for name in ("000000.png", "000001.png", "000002.png"):
        fogged = cv2.imread(str(tmp_path / "fog" / "images" / name)).astype(float)
        plain = cv2.imread(str(tmp_path / "clear" / "images" / name)).astype(float)
        # the same poses; inside the patch the view fades to the fog colour (200, 200, 205)
        assert np.abs(fogged - 202).mean() < 0.5 * np.abs(plain - 202).mean()


def test_export_merges_several_scenarios_and_profiles(tmp_path: Path) -> None:
    out = tmp_path / "merged"
    with contextlib.redirect_stderr(io.StringIO()):
        code = main(["sim", "export-dataset", "--scenario", "default_row", "--scenario", "two_rows", "--profile", "hyqreal", "--profile", "aliengo", "--images", "4", str(out)])
    assert code == 0
    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(str(out / "annotations.json"))
    infos = [img["vinum"] for img in coco.loadImgs(coco.getImgIds())]
    assert {(i["scenario"], i["profile"]) for i in infos} == {("default_row", "hyqreal"), ("default_row", "aliengo"), ("two_rows", "hyqreal"), ("two_rows", "aliengo")}
    assert {(img["width"], img["height"]) for img in coco.loadImgs(coco.getImgIds())} == {(672, 376), (424, 240)}


def test_valid_and_held_out_need_randomise(tmp_path: Path, capsys) -> None:
    assert main(["sim", "export-dataset", "--images", "2", "--held-out", "2", str(tmp_path / "x")]) == 2
    assert "--valid and --held-out need --randomise" in capsys.readouterr().err


def test_trunks_the_fog_hides_are_ignore_regions_not_trunks_to_find(tmp_path: Path) -> None:
    # the shipped fog scenario at 0.6 /m: a trunk beyond ~3.8 m keeps under a tenth of its contrast
    thick = tmp_path / "thick_fog.yaml"
    thick.write_text((REPO / "config/scenarios/fog.yaml").read_text().replace("density: 0.25", "density: 0.6"))
    with make_sim_robot(thick, REPO / "config/robots/hyqreal.yaml", seed=2) as robot:
        assert robot.scenario.fog.density == 0.6
        export_dataset(robot, tmp_path / "fog", 6, seed=2, progress=False)
    with make_sim_robot(REPO / "config/scenarios/default_row.yaml", REPO / "config/robots/hyqreal.yaml", seed=2) as robot:
        export_dataset(robot, tmp_path / "clear", 6, seed=2, progress=False)
    with contextlib.redirect_stdout(io.StringIO()):
        fog, clear = COCO(str(tmp_path / "fog" / "annotations.json")), COCO(str(tmp_path / "clear" / "annotations.json"))
    hidden = fog.loadAnns(fog.getAnnIds(iscrowd=True))
    seen = fog.loadAnns(fog.getAnnIds(iscrowd=False))
    assert hidden and seen
    assert all(a["contrast"] < MIN_CONTRAST for a in hidden) and all(a["contrast"] >= MIN_CONTRAST for a in seen)
    # hidden trunks are the far ones: smaller in the image, and beyond ln(10) / 0.6 = 3.8 m by their contrast
    assert np.median([a["area"] for a in hidden]) < np.median([a["area"] for a in seen])
    assert all(-np.log(max(a["contrast"], 1e-9)) / 0.6 > 3.8 for a in hidden)
    assert not clear.getAnnIds(iscrowd=True) and all(a["contrast"] == 1.0 for a in clear.loadAnns(clear.getAnnIds()))
    # training leaves the ignore regions out
    dataset = CocoInstances(tmp_path / "fog")
    assert sum(len(dataset[i].boxes) for i in range(len(dataset))) == len(seen)
