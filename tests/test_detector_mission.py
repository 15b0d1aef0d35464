"""A mission with the Mask R-CNN in the loop: a checkpoint trained here on a handful of simulator images.

Plumbing, not accuracy: ``vinum run --set segmenter=maskrcnn`` finds the cached model by
name (or the checkpoint and thread count of a ``--perception-config`` file), runs it
off the tick thread, and ends the mission cleanly; a missing model is a one-line error.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")

from vinum_bt.perception.train import TrainSettings, train  # noqa: E402
from vinum_bt.robot.sim import make_sim_robot  # noqa: E402
from vinum_bt.robot.sim.dataset import export_dataset  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow  # training and whole missions


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("mission_model")
    with make_sim_robot("default_row", "hyqreal", seed=2) as robot:
        export_dataset(robot, root / "train", 4, seed=2, progress=False)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        settings = TrainSettings(variant="mobilenet_v3_lite", epochs=2, batch_size=2, lr=1e-3, min_size=192, max_size=352, device="cpu", rois_per_image=32, checkpoint_every=0)
        train(root, root / "m.pt", settings, progress=False, export=root / "weights.pt")
    finally:
        torch.set_num_threads(threads)
    return root / "weights.pt"


def _run(tmp_path: Path, cache: Path, *extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO), "VINUM_CACHE": str(cache)}
    args = ["run", "--set", "segmenter=maskrcnn", "--max-time", "40", "--view", "none", "--out", str(tmp_path / "out"), "--log", str(tmp_path / "trial.jsonl"), *extra]
    return subprocess.run([sys.executable, "-m", "vinum_bt", *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=600)


def _detector_results(log: Path) -> list[dict]:
    """The distinct background-detector results the ticks showed."""
    seen = {}
    for line in log.read_text().splitlines():
        shown = (json.loads(line).get("mission") or {}).get("detector")
        if shown:
            seen[shown["results"]] = shown
    return list(seen.values())


def test_the_mission_runs_the_cached_model_found_by_name(tmp_path, checkpoint) -> None:
    cache = tmp_path / "cache"
    (cache / "detector").mkdir(parents=True)
    (cache / "detector" / "sim.pt").write_bytes(checkpoint.read_bytes())
    # a perception file that lowers the score threshold (an untrained model is unsure) and sets the threads
    config = tmp_path / "perception.yaml"
    text = (REPO / "config" / "perception.yaml").read_text()
    config.write_text(
        text.replace(
            "    score_threshold: 0.5\n    mask_threshold: 0.5\n    detections_per_img: 20", "    score_threshold: 0.0\n    mask_threshold: 0.5\n    detections_per_img: 20"
        ).replace("    threads: 0 ", "    threads: 1 ")
    )
    assert config.read_text() != text
    run = _run(tmp_path, cache, "--perception-config", str(config))
    assert run.returncode in (0, 1), run.stderr  # the mission may not finish the row: plumbing only
    assert "Traceback" not in run.stderr
    assert "vineyard_row:" in run.stdout and (tmp_path / "out" / "score.json").is_file()
    results = _detector_results(tmp_path / "trial.jsonl")
    assert results and all(r["segmenter"] == "maskrcnn" and r["latency_s"] > 0 for r in results)


def test_a_checkpoint_given_in_the_perception_file_is_used(tmp_path, checkpoint) -> None:
    config = tmp_path / "perception.yaml"
    text = (REPO / "config" / "perception.yaml").read_text()
    config.write_text(
        text.replace('    checkpoint: ""', f'    checkpoint: "{checkpoint}"').replace(
            "    score_threshold: 0.5\n    mask_threshold", "    score_threshold: 0.0\n    mask_threshold"
        )
    )
    run = _run(tmp_path, tmp_path / "empty_cache", "--perception-config", str(config))
    assert run.returncode in (0, 1), run.stderr
    assert _detector_results(tmp_path / "trial.jsonl")


def test_no_cached_model_is_a_one_line_error_naming_the_command(tmp_path) -> None:
    run = _run(tmp_path, tmp_path / "empty_cache")
    assert run.returncode == 2
    lines = [line for line in run.stderr.splitlines() if "error" in line]
    assert len(lines) == 1 and "vinum detector train --preset sim" in lines[0] and "Traceback" not in run.stderr


class _Sleepy:
    """A slow segmenter (a forward pass of ``seconds``) that finds nothing."""

    name, slow = "sleepy", True

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def segment(self, rgb):
        import time

        time.sleep(self.seconds)
        return []


def test_simulated_time_does_not_race_ahead_of_a_slow_detector() -> None:
    from behaviours.detect import SIM_PACE_S, TrunkSensing
    from vinum_bt.perception.pipeline import BackgroundDetector, TrunkDetector
    from vinum_bt.runner.context import MissionContext

    with make_sim_robot("default_row", "hyqreal", seed=0) as robot:
        context = MissionContext(robot=robot)
        context.services["detectors"] = {("sleepy", "", "[]", False): BackgroundDetector(TrunkDetector(_Sleepy(0.35)))}
        sensing = TrunkSensing(context, "sleepy", "", {})
        polls = 0
        while sensing.poll() is None:
            polls += 1
            robot.advance(SIM_PACE_S)
            assert polls < 50, "simulated time ran ahead of the detector"
        # about 0.35 s / 0.1 s polls of waiting, not thousands of instant ones
        assert 2 <= polls <= 10
