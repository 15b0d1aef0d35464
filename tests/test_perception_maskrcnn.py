"""Mask R-CNN: a tiny training run learns, checkpoints load and predict, resume continues, the CLI works."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

sys.path.insert(0, str(Path(__file__).parent / "fixtures" / "perception"))
from scenes import Scene, render, write_coco  # noqa: E402

from vinum_bt.cli import main  # noqa: E402
from vinum_bt.errors import VinumError  # noqa: E402
from vinum_bt.perception.coco import CocoInstances  # noqa: E402
from vinum_bt.perception.config import MaskRCNNConfig  # noqa: E402
from vinum_bt.perception.maskrcnn import MaskRCNNSegmenter, build_model  # noqa: E402
from vinum_bt.perception.pipeline import make_detector  # noqa: E402
from vinum_bt.perception.segmenter import Instance  # noqa: E402
from vinum_bt.perception.train import TrainSettings, train  # noqa: E402

pytestmark = pytest.mark.slow  # Mask R-CNN training (a module-scoped tiny training run)

TINY = TrainSettings(variant="mobilenet_v3", epochs=100, batch_size=2, min_size=240, max_size=320, device="cpu", flip=False, checkpoint_every=0, rois_per_image=64, max_iterations=20)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    # one thread: on a loaded 2-core machine two OpenMP threads spin-wait for each
    # other and a training step costs ~8x the CPU time
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("coco")
    write_coco(root / "train", 2, seed=1)  # two images, batch of two: every iteration sees the same batch
    write_coco(root / "valid", 1, seed=2)
    result = train(root, root / "tiny.pt", TINY, progress=False)
    yield root, result
    torch.set_num_threads(threads)


def test_coco_reader_decodes_masks_boxes_and_labels(trained):
    root, _ = trained
    dataset = CocoInstances(root, ("train",))
    assert dataset.categories == ["trunk", "ball"]
    sample = dataset[0]
    assert sample.rgb.shape == (240, 320, 3)
    assert sample.masks.shape[1:] == (240, 320) and len(sample.masks) == len(sample.boxes) == len(sample.labels)
    assert set(sample.labels.tolist()) <= {1, 2}
    for mask, box in zip(sample.masks, sample.boxes):
        ys, xs = np.nonzero(mask)
        assert box.tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]


def test_tiny_training_loss_is_finite_and_falls(trained):
    _, result = trained
    losses = result.losses
    assert len(losses) == 20 and all(math.isfinite(v) for v in losses)
    assert np.mean(losses[-5:]) < 0.7 * np.mean(losses[:5])
    assert result.checkpoint.is_file() and Path(str(result.checkpoint) + ".loss.png").is_file()


def test_checkpoint_loads_and_predicts_instances(trained):
    root, result = trained
    segmenter = MaskRCNNSegmenter(MaskRCNNConfig(checkpoint=str(result.checkpoint), device="cpu", score_threshold=0.0, detections_per_img=5))
    assert segmenter.slow and segmenter.categories == ["trunk", "ball"]
    frame = render(Scene(trunks=[(1.5, 0.1, 0.05, 1.2)], width=320, height=240, fx=230.0))
    instances = segmenter.segment(frame.rgb)
    assert 0 < len(instances) <= 5
    for inst in instances:
        assert isinstance(inst, Instance)
        assert inst.mask.shape == (240, 320) and inst.mask.dtype == bool and inst.mask.any()
        assert len(inst.box) == 4 and 0.0 <= inst.score <= 1.0 and inst.label in ("trunk", "ball")
    detector = make_detector("maskrcnn", checkpoint=result.checkpoint, device="cpu", score_threshold=0.0)
    assert detector.slow
    assert all(d.source == "maskrcnn" and math.isfinite(d.x) for d in detector.detect(frame))


def test_checkpoint_of_another_variant_is_refused(trained):
    _, result = trained
    with pytest.raises(VinumError, match="holds a mobilenet_v3 model"):
        MaskRCNNSegmenter(MaskRCNNConfig(checkpoint=str(result.checkpoint), variant="resnet50_fpn_v2", device="cpu"))


def test_resume_continues_the_counters_and_history(trained, tmp_path):
    root, result = trained
    resumed = train(root, tmp_path / "resumed.pt", TrainSettings(**{**TINY.__dict__, "max_iterations": 2}), resume=result.checkpoint, progress=False)
    assert resumed.iteration == 22 and len(resumed.losses) == 2
    state = torch.load(tmp_path / "resumed.pt", weights_only=True)
    assert len(state["history"]) == 22 and state["optimizer"]["state"]


def test_resnet50_fpn_v2_builds_without_downloading():
    model = build_model("resnet50_fpn_v2", num_classes=3, min_size=240, max_size=320)
    assert model.roi_heads.mask_predictor.mask_fcn_logits.out_channels == 3


def test_cli_eval_and_predict(trained, tmp_path, capsys):
    root, result = trained
    assert main(["detector", "eval", "--coco", str(root), "--checkpoint", str(result.checkpoint), "--device", "cpu", "--quiet", "--json", str(tmp_path / "ap.json")]) == 0
    out = capsys.readouterr().out
    assert "AP50" in out and "segm" in out and "bbox" in out
    image = root / "valid" / "0001.png"
    assert main(["detector", "predict", str(image), "--segmenter", "red_balls", "-o", str(tmp_path / "o.png")]) == 0
    assert "ball" in capsys.readouterr().out and (tmp_path / "o.png").is_file()
    assert main(["detector", "train", "--coco", str(root), "--out", str(tmp_path / "cli.pt"), "--max-iterations", "1", "--rois-per-image", "32", "--min-size", "240", "--max-size", "320", "--device", "cpu", "--quiet"]) == 0
    assert "trained 1 iterations" in capsys.readouterr().out and (tmp_path / "cli.pt").is_file()
    assert main(["detector", "predict", str(image), "--checkpoint", str(tmp_path / "missing.pt")]) == 2
    assert "checkpoint not found" in capsys.readouterr().err
