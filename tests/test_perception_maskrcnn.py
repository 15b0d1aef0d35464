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
from vinum_bt.perception.train import Stopped, TrainSettings, train  # noqa: E402

pytestmark = pytest.mark.slow  # Mask R-CNN training (a module-scoped tiny training run)

TINY = TrainSettings(
    variant="mobilenet_v3", epochs=100, batch_size=2, min_size=240, max_size=320, device="cpu", flip=False, checkpoint_every=0, rois_per_image=64, max_iterations=20
)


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
    assert "mask AP" in out and "box AP" in out and "in-distribution maskrcnn" in out
    image = root / "valid" / "0001.png"
    assert main(["detector", "predict", str(image), "--segmenter", "red_balls", "-o", str(tmp_path / "o.png")]) == 0
    assert "ball" in capsys.readouterr().out and (tmp_path / "o.png").is_file()
    assert (
        main(
            [
                "detector",
                "train",
                "--coco",
                str(root),
                "--out",
                str(tmp_path / "cli.pt"),
                "--max-iterations",
                "1",
                "--rois-per-image",
                "32",
                "--min-size",
                "240",
                "--max-size",
                "320",
                "--device",
                "cpu",
                "--quiet",
            ]
        )
        == 0
    )
    assert "trained 1 iterations" in capsys.readouterr().out and (tmp_path / "cli.pt").is_file()
    assert main(["detector", "predict", str(image), "--checkpoint", str(tmp_path / "missing.pt")]) == 2
    assert "checkpoint not found" in capsys.readouterr().err


LITE = TrainSettings(**{**TINY.__dict__, "variant": "mobilenet_v3_lite", "lr": 1e-3, "max_iterations": 0, "epochs": 1})


def _empty_image_dataset(root: Path) -> Path:
    """A COCO folder with one image and no instances (14 % of exported views see no trunk)."""
    import json

    import cv2

    root.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(root / "empty.png"), np.full((240, 320, 3), 90, np.uint8))
    (root / "annotations.json").write_text(
        json.dumps(
            {"images": [{"id": 1, "file_name": "empty.png", "width": 320, "height": 240}], "annotations": [], "categories": [{"id": 1, "name": "trunk"}, {"id": 2, "name": "ball"}]}
        )
    )
    return root


def test_flipping_an_image_without_trunks_trains(tmp_path):
    from vinum_bt.perception.train import to_target

    sample = CocoInstances(_empty_image_dataset(tmp_path / "empty"))[0]
    image, target = to_target(sample, torch.device("cpu"), flip=True)
    assert target["masks"].shape == (0, 240, 320) and image.shape == (3, 240, 320)
    settings = TrainSettings(**{**LITE.__dict__, "flip": True, "batch_size": 1, "epochs": 2, "seed": 1})
    # seed 1 flips the image in its second epoch (the draw is 0.20 < 0.5), the case that crashed
    result = train([tmp_path / "empty"], tmp_path / "e.pt", settings, progress=False)
    assert result.iteration == 2


def test_the_lite_variant_learns_and_several_datasets_train_as_one(trained, tmp_path):
    root, _ = trained
    result = train([root, root / "valid"], tmp_path / "lite.pt", TrainSettings(**{**LITE.__dict__, "epochs": 12, "batch_size": 3}), progress=False)
    assert result.iteration == 12  # 2 + 1 images, batches of 3
    assert np.mean(result.losses[-3:]) < 0.7 * np.mean(result.losses[:3])


def test_a_budget_stops_and_saves(trained, tmp_path):
    root, _ = trained
    result = train(root, tmp_path / "b.pt", TrainSettings(**{**LITE.__dict__, "epochs": 50, "budget_s": 1e-6}), progress=False)
    assert result.stopped is Stopped.BUDGET and result.iteration == 0 and (tmp_path / "b.pt").is_file()


def test_resuming_a_spent_budget_says_so_and_how_to_go_on(trained, tmp_path, capsys):
    root, _ = trained
    train(root, tmp_path / "b.pt", TrainSettings(**{**LITE.__dict__, "epochs": 50, "budget_s": 1e-6}), progress=False)
    argv = ["detector", "train", "--coco", str(root), "--resume", str(tmp_path / "b.pt"), "--quiet"]
    assert main([*argv, "--budget-min", "1e-7"]) == 0
    out = capsys.readouterr().out
    assert "nothing to do: its 0 min budget is spent" in out and "--budget-min" in out and "epoch" not in out.split("\n")[0]


def test_ctrl_c_saves_and_the_run_resumes_from_there(trained, tmp_path):
    root, _ = trained

    def interrupt(iteration, loss):
        if iteration == 3:
            raise KeyboardInterrupt

    settings = TrainSettings(**{**LITE.__dict__, "epochs": 10, "checkpoint_every": 0})
    result = train(root, tmp_path / "c.pt", settings, progress=False, on_iteration=interrupt, export=tmp_path / "c_weights.pt")
    assert result.stopped is Stopped.INTERRUPTED and result.iteration == 3
    state = torch.load(tmp_path / "c.pt", weights_only=True)
    assert state["iteration"] == 3 and len(state["history"]) == 3
    resumed = train(root, tmp_path / "c.pt", TrainSettings(**{**settings.__dict__, "epochs": 4}), resume=tmp_path / "c.pt", progress=False)
    assert resumed.iteration == 4 and resumed.stopped is Stopped.EPOCHS


def test_the_weights_only_export_predicts_but_cannot_resume(trained, tmp_path, capsys):
    root, result = trained
    out = tmp_path / "w.pt"
    assert main(["detector", "export", str(result.checkpoint), str(out)]) == 0
    assert "weights only" in capsys.readouterr().out
    weights = torch.load(out, weights_only=True)
    assert "optimizer" not in weights and "history" not in weights
    assert out.stat().st_size < 0.6 * result.checkpoint.stat().st_size
    segmenter = MaskRCNNSegmenter(MaskRCNNConfig(checkpoint=str(out), device="cpu", score_threshold=0.0))
    assert segmenter.categories == ["trunk", "ball"]
    with pytest.raises(VinumError, match="weights-only export and cannot be resumed"):
        train(root, tmp_path / "x.pt", TINY, resume=out, progress=False)


def test_no_checkpoint_means_the_cached_model_or_a_one_line_error(trained, tmp_path, monkeypatch, capsys):
    _, result = trained
    monkeypatch.setenv("VINUM_CACHE", str(tmp_path / "cache"))
    with pytest.raises(VinumError) as caught:
        make_detector("maskrcnn", device="cpu")
    message = str(caught.value)
    assert "vinum detector train --preset sim" in message and str(tmp_path / "cache" / "detector" / "sim.pt") in message and "\n" not in message
    from vinum_bt.perception.maskrcnn import cached_model

    cached_model().parent.mkdir(parents=True)
    cached_model().write_bytes(result.checkpoint.read_bytes())
    threads = torch.get_num_threads()
    try:
        detector = make_detector("maskrcnn", device="cpu", threads=1)
        assert detector.segmenter.config.checkpoint == str(cached_model()) and torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(threads)


def test_the_learning_rate_warms_up_then_follows_the_cosine():
    from vinum_bt.perception.train import learning_rate

    s = TrainSettings(lr=1e-3, schedule="cosine", warmup=10)
    assert learning_rate(s, 0, 0.0) == pytest.approx(1e-4)
    assert learning_rate(s, 9, 0.0) == pytest.approx(1e-3)
    assert learning_rate(s, 100, 0.5) == pytest.approx(1e-3 * (0.05 + 0.95 * 0.5))
    assert learning_rate(s, 100, 1.0) == pytest.approx(5e-5)
    assert learning_rate(TrainSettings(lr=3e-4), 100, 0.9) == pytest.approx(3e-4)


def test_a_per_image_normalised_network_sees_a_dim_frame_as_the_bright_one():
    from vinum_bt.perception.maskrcnn import PerImageTransform

    rgb = render(Scene(trunks=[(0.2, 2.0, 0.05, 1.0), (-0.6, 3.0, 0.05, 1.0)], width=320, height=240)).rgb
    bright = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float() / 255.0
    model = build_model("mobilenet_v3_lite", 3, min_size=240, max_size=320, normalise="per_image")
    assert isinstance(model.transform, PerImageTransform)
    dim = bright * 0.3  # low light: a third of the exposure
    assert torch.allclose(model.transform.normalize(dim), model.transform.normalize(bright), atol=1e-4)
    fixed = build_model("mobilenet_v3_lite", 3, min_size=240, max_size=320)
    assert not torch.allclose(fixed.transform.normalize(dim), fixed.transform.normalize(bright), atol=0.1)  # torchvision's constants do not
    with pytest.raises(VinumError, match="unknown input normalisation"):
        build_model("mobilenet_v3_lite", 3, normalise="histogram")


def test_the_normalisation_travels_with_the_checkpoint_and_its_weights_only_export(trained, tmp_path):
    from vinum_bt.perception.maskrcnn import PerImageTransform, export_weights, load_checkpoint, model_from_checkpoint

    root, _ = trained
    settings = TrainSettings(**{**LITE.__dict__, "epochs": 1, "normalise": "per_image", "light_jitter": True})
    result = train(root, tmp_path / "n.pt", settings, progress=False)
    assert load_checkpoint(result.checkpoint)["normalise"] == "per_image"
    weights = export_weights(result.checkpoint, tmp_path / "n_weights.pt")
    assert isinstance(model_from_checkpoint(load_checkpoint(weights)).transform, PerImageTransform)
    old = {k: v for k, v in load_checkpoint(weights).items() if k != "normalise"}  # written before the option existed
    assert not isinstance(model_from_checkpoint(old).transform, PerImageTransform)


def test_the_light_jitter_stays_an_image_and_keeps_low_light_unseen():
    from vinum_bt.perception.train import jitter_light

    image = torch.rand(3, 40, 60)
    draws = [jitter_light(image, np.random.default_rng(seed)) for seed in range(200)]
    assert all(d.shape == image.shape and float(d.min()) >= 0.0 and float(d.max()) <= 1.0 for d in draws)
    ratio = np.array([float(d.mean() / image.mean()) for d in draws])
    assert ratio.min() > 0.3 and ratio.max() > 1.0  # darker and brighter, never the held-out x0.25-0.42 of the scene's light
    assert torch.equal(jitter_light(image, np.random.default_rng(5)), jitter_light(image, np.random.default_rng(5)))
