"""Colour segmentation and the trunk detector on exactly ray-cast synthetic frames."""

import math
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "fixtures" / "perception"))
from scenes import Scene, render

from vinum_bt.errors import VinumError
from vinum_bt.perception.config import load_perception_config
from vinum_bt.perception.pipeline import BackgroundDetector, TrunkDetector, make_detector, make_segmenter
from vinum_bt.perception.segmenter import Instance

TRUNKS = [(1.2, 0.35, 0.04, 1.2), (1.6, -0.3, 0.05, 1.1), (1.9, 0.1, 0.045, 1.3)]
BALLS = [(1.1, 0.45, 0.08), (1.4, -0.6, 0.1), (2.0, -0.15, 0.09)]


def _nearest_error(detections, truths):
    return [min(math.hypot(d.x - t[0], d.y - t[1]) for d in detections) for t in truths]


def test_bark_segmenter_finds_each_trunk_once():
    frame = render(Scene(trunks=TRUNKS))
    instances = make_segmenter("bark").segment(frame.rgb)
    assert len(instances) == len(TRUNKS)
    for inst in instances:
        ids = set(np.unique(frame.segmentation[inst.mask])) - {0}
        assert len(ids) == 1  # one instance never spans two trunks
        assert inst.label == "trunk"


def test_red_balls_segmenter_finds_every_ball_and_no_trunk():
    frame = render(Scene(trunks=TRUNKS, balls=BALLS))
    detections = make_detector("red_balls", "center").detect(frame)
    assert len(detections) == len(BALLS)
    assert max(_nearest_error(detections, BALLS)) < 0.01


@pytest.mark.parametrize("method", ["center", "lower_band", "bottom_center"])
def test_trunk_points_within_2cm_at_1_to_2m(method):
    frame = render(Scene(trunks=TRUNKS))
    detections = make_detector("bark", method).detect(frame)
    assert len(detections) == len(TRUNKS)
    assert max(_nearest_error(detections, TRUNKS)) < 0.02
    assert all(1.0 < d.range_m < 2.2 and d.source == "bark" and d.stamp == 1.0 for d in detections)


def test_axis_correction_moves_points_from_the_surface_to_the_axis():
    frame = render(Scene(trunks=[(1.5, 0.0, 0.06, 1.2)]))
    config = load_perception_config()
    segmenter = make_segmenter("bark", config)
    surface = TrunkDetector(segmenter, config.trunk_point.__class__(method="center", axis_correction=False)).detect(frame)[0]
    axis = TrunkDetector(segmenter, config.trunk_point.__class__(method="center", axis_correction=True)).detect(frame)[0]
    assert surface.x == pytest.approx(1.5 - 0.06, abs=0.01)
    assert axis.x == pytest.approx(1.5, abs=0.01)


def test_mask_without_valid_depth_is_dropped():
    frame = render(Scene(trunks=TRUNKS))
    frame.depth[:] = np.nan
    assert make_detector("bark").detect(frame) == []


def test_unknown_names_are_user_errors_with_hints():
    with pytest.raises(VinumError, match="did you mean 'bark'"):
        make_detector("barc")
    with pytest.raises(VinumError, match="trunk_point.method must be one of center, lower_band"):
        make_detector("bark", "middle")
    with pytest.raises(VinumError, match="unknown key 'segmenters.bark.min_areaa' .hint: did you mean 'min_area_px'"):
        make_detector("bark", min_areaa=3)


def test_maskrcnn_without_a_checkpoint_or_cached_model_is_a_user_error(tmp_path, monkeypatch):
    pytest.importorskip("torch")  # the detector extra
    monkeypatch.setenv("VINUM_CACHE", str(tmp_path))
    with pytest.raises(VinumError, match="no trained Mask R-CNN.*vinum detector train --preset sim"):
        make_detector("maskrcnn")


def test_bad_config_file_reports_every_problem_with_positions(tmp_path):
    path = tmp_path / "perception.yaml"
    path.write_text("trunk_point: {method: lowerband}\nsegmenters:\n  bark:\n    kind: colour\n    ranges:\n      - {low: [200, 0, 0], high: [20, 255, 255]}\n    open_px: three\n")
    with pytest.raises(VinumError) as info:
        load_perception_config(path)
    text = str(info.value)
    assert f"{path}:1:23: error: trunk_point.method must be one of" in text and "did you mean 'lower_band'" in text
    assert f"{path}:6:16: error: segmenters.bark.ranges[0].low[0] is a hue, must be <= 179, got 200" in text
    assert f"{path}:7:14: error: segmenters.bark.open_px must be a whole number, got 'three'" in text


def test_an_above_ground_range_that_is_not_true_or_false_is_named_with_its_position(tmp_path):
    path = tmp_path / "perception.yaml"
    path.write_text(
        "segmenters:\n  bark:\n    kind: colour\n    ranges:\n      - {low: [0, 0, 0], high: [20, 255, 255], above_ground: maybe}\n"
        "      - {low: [0, 0, 0], high: [20, 255, 255], above_grund: true}\n    ground_range_m: -1\n"
    )
    with pytest.raises(VinumError) as info:
        load_perception_config(path)
    text = str(info.value)
    assert f"{path}:5:62: error: segmenters.bark.ranges[0].above_ground must be true or false, got 'maybe'" in text
    assert f"{path}:6:48: error: unknown key 'segmenters.bark.ranges[1].above_grund' (hint: did you mean 'above_ground'?)" in text
    assert f"{path}:7:21: error: segmenters.bark.ground_range_m must be positive, got -1" in text


class _GatedSegmenter:
    """A segmenter that blocks until the test opens the gate (stands in for a slow network)."""

    name = "gated"
    slow = True

    def __init__(self):
        self.gate = threading.Event()

    def segment(self, rgb):
        self.gate.wait(10)
        mask = np.zeros(rgb.shape[:2], bool)
        mask[200:300, 300:310] = True
        return [Instance(mask, (300.0, 200.0, 310.0, 300.0), 0.9, "trunk")]


def test_background_detector_never_blocks_and_delivers_once():
    frame = render(Scene(trunks=TRUNKS))
    segmenter = _GatedSegmenter()
    background = BackgroundDetector(TrunkDetector(segmenter))
    assert background.detector.slow
    assert background.submit(frame) is True
    assert background.submit(frame) is False  # busy: refused, not queued
    assert background.poll() is None  # not ready yet, and poll returned at once
    segmenter.gate.set()
    background.wait(10)
    result = background.poll()
    assert result is not None and len(result) == 1 and result[0].score == pytest.approx(0.9)
    assert background.poll() is None  # each result once


def test_background_detector_hands_worker_errors_to_poll():
    class Broken:
        name, slow = "broken", True

        def segment(self, rgb):
            raise RuntimeError("boom")

    background = BackgroundDetector(TrunkDetector(Broken()))
    background.submit(render(Scene(width=64, height=48, fx=50.0)))
    background.wait(10)
    with pytest.raises(RuntimeError, match="boom"):
        background.poll()


def test_default_trunk_point_is_the_measured_winner():
    # docs/perception.md: the centre pixel with the axis correction was the most accurate
    assert make_detector("bark").trunk_point.method == "center"
    assert make_detector("bark", "").trunk_point.method == "center"  # what a port with no value passes
    assert make_detector("bark", "bottom_center").trunk_point.method == "bottom_center"


@pytest.mark.parametrize("method", ["lower_band", "bottom_center"])
def test_a_blob_merging_a_trunk_with_one_behind_keeps_the_near_trunks_pixels(method):
    # seen down a row, a trunk 2.2 m away and the next one 0.8 m behind it touch in the image and
    # the colour segmenter returns one blob; the lower band held both (Aliengo, default_row seed 0:
    # the landmark 3 cm off sideways, so the relocation and the arm 3-4 cm off)
    from vinum_bt.perception.depth import ReliableDepth
    from vinum_bt.perception.trunk_point import trunk_pixel

    depth = np.full((120, 60), np.nan, np.float32)
    mask = np.zeros((120, 60), bool)
    mask[40:101, 10:20], depth[40:101, 10:20] = True, 2.2  # the near trunk, its foot lowest
    mask[20:91, 20:28], depth[20:91, 20:28] = True, 3.0  # the one behind, its foot higher
    point = trunk_pixel(method, mask, depth, ReliableDepth(depth))
    assert point.u == pytest.approx(14.5) and point.depth == pytest.approx(2.2) and point.width_px == 10
    alone = trunk_pixel(method, mask & (depth < 2.5), depth, ReliableDepth(depth))
    assert (alone.u, alone.depth, alone.width_px) == (point.u, point.depth, point.width_px)
    depth[80:101, 10:14] = np.nan  # no depth on the near trunk's left: no sign of another trunk, its width stays
    holed = trunk_pixel(method, mask, depth, ReliableDepth(depth))
    assert holed.u == pytest.approx(14.5) and holed.width_px == 10
