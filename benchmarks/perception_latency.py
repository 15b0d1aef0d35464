"""Per-frame and per-query cost of the perception path (issue 5's benchmarks).

* the colour path at 640x480 on one core: the bark segmenter alone and the whole
  TrunkDetector.detect (segment + reliable depth + deprojection), target <= 5 ms;
* reliable depth per query: the integral-image ReliableDepth against the paper's loop
  (reference), on depth images with holes of growing size;
* Mask R-CNN forward passes per 640x480 frame for both variants (randomly initialised:
  the cost does not depend on the weights beyond how many detections pass the
  threshold), on the CPU, and on CUDA when there is one.

* with ``--trained CKPT --images DIR``: the trained segmenter (what a mission runs,
  ``MaskRCNNSegmenter.segment``: forward pass, mask cut-out) on real frames, 1 and 2
  torch threads interleaved three times, median and p90 per thread count.

    .venv/bin/python benchmarks/perception_latency.py [--repeats 20] [--skip-maskrcnn]
    .venv/bin/python benchmarks/perception_latency.py --trained ~/.cache/vinum_bt/detector/sim.pt --images ~/.cache/vinum_bt/datasets/sim/valid
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "perception"))
from scenes import Scene, render  # noqa: E402

from vinum_bt.perception.depth import ReliableDepth, reliable_depth_reference  # noqa: E402
from vinum_bt.perception.ground import clear_of_ground  # noqa: E402
from vinum_bt.perception.pipeline import make_detector  # noqa: E402


def timed(fn, repeats: int) -> float:
    """Fastest wall time of ``fn()`` in milliseconds (after one warm-up call).

    The minimum, not the median: on a shared machine other work only ever adds time.
    """
    fn()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        samples.append((time.perf_counter() - start) * 1000)
    return min(samples)


def colour_path(repeats: int) -> None:
    cv2.setNumThreads(1)
    frame = render(Scene(trunks=[(1.2, 0.35, 0.04, 1.2), (1.6, -0.3, 0.05, 1.1), (1.9, 0.1, 0.045, 1.3), (2.6, -0.1, 0.04, 1.2)]))
    detector = make_detector("bark")
    hsv = timed(lambda: cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2HSV), repeats)
    segment = timed(lambda: detector.segmenter.segment(frame.rgb), repeats)
    detect = timed(lambda: detector.detect(frame), repeats)
    print("colour path, 640x480, one OpenCV thread (fastest of N, ms)")
    print(f"  HSV conversion only      {hsv:7.2f}")
    print(f"  bark segmenter           {segment:7.2f}")
    print(f"  TrunkDetector.detect     {detect:7.2f}   (target <= 5 ms: {'met' if detect <= 5 else 'NOT met'})")
    robust = make_detector("bark_robust")
    ground = timed(lambda: clear_of_ground(frame, robust.segmenter.config.ground_clearance_m, robust.segmenter.config.ground_range_m), repeats)
    detect_robust = timed(lambda: robust.detect(frame), repeats)
    print(f"  bark_robust detect       {detect_robust:7.2f}   (of which the pixels clear of the ground: {ground:.2f})")


def reliable_depth(repeats: int) -> None:
    rng = np.random.default_rng(0)
    print("reliable depth per query, 640x480 (fastest of N, microseconds)")
    print(f"  {'hole around the point':24}{'paper loop':>12}{'integral':>12}{'speed-up':>10}")
    for hole in (0, 10, 40, 120):
        depth = rng.uniform(0.5, 6.0, (480, 640)).astype(np.float32)
        depth[rng.random(depth.shape) < 0.05] = np.nan
        if hole:
            depth[240 - hole : 240 + hole, 320 - hole : 320 + hole] = np.nan
        fast = ReliableDepth(depth)
        assert abs(fast(320, 240) - reliable_depth_reference(depth, 320, 240)) < 1e-4
        ref_us = timed(functools.partial(reliable_depth_reference, depth, 320, 240), repeats) * 1000
        fast_us = timed(functools.partial(fast, 320, 240), repeats) * 1000
        print(f"  {f'{2 * hole} px square':24}{ref_us:12.1f}{fast_us:12.1f}{ref_us / fast_us:9.1f}x")
    build = timed(functools.partial(ReliableDepth, depth), repeats)
    print(f"  building the integral images once per frame: {build:.2f} ms")


def _forward(model: Any, tensor: Any, device: str) -> Callable[[], None]:
    """One forward pass of ``model`` on ``tensor``, waiting for the GPU when on one."""
    import torch

    def run() -> None:
        with torch.inference_mode():
            model([tensor])
        if device == "cuda":
            torch.cuda.synchronize()

    return run


def maskrcnn(repeats: int) -> None:
    import torch

    from vinum_bt.perception.maskrcnn import build_model

    image = render(Scene(trunks=[(1.2, 0.35, 0.04, 1.2), (1.6, -0.3, 0.05, 1.1)])).rgb
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    print("Mask R-CNN forward pass per 640x480 frame, min_size 480 (fastest of N, ms)")
    for threads in (1, 2):
        torch.set_num_threads(threads)
        for device in devices:
            if device == "cuda" and threads > 1:
                continue
            for variant in ("mobilenet_v3", "resnet50_fpn_v2"):
                model = build_model(variant, num_classes=3, min_size=480, max_size=640, score_threshold=0.5, detections_per_img=20).eval().to(device)
                tensor = torch.from_numpy(image).permute(2, 0, 1).float().div(255).to(device)

                label = f"{device}" + (f", {threads} thread(s)" if device == "cpu" else "")
                print(f"  {variant:16} {label:22} {timed(_forward(model, tensor, device), max(3, repeats // 4)):8.1f}")


def trained(checkpoint: str, images: str, count: int = 30) -> None:
    import statistics

    import torch

    from vinum_bt.perception.config import MaskRCNNConfig
    from vinum_bt.perception.maskrcnn import MaskRCNNSegmenter

    files = sorted(Path(images).expanduser().rglob("*.png"))
    frames = [cv2.cvtColor(cv2.imread(str(f)), cv2.COLOR_BGR2RGB) for f in files[: 4 * count]]
    if not frames:
        raise SystemExit(f"no PNG images under {images}")
    shape = max({f.shape for f in frames}, key=lambda s: sum(f.shape == s for f in frames))
    frames = [f for f in frames if f.shape == shape][:count]
    segmenter = MaskRCNNSegmenter(MaskRCNNConfig(checkpoint=str(Path(checkpoint).expanduser()), device="cpu", score_threshold=0.5, detections_per_img=20))
    times: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(3):  # interleaved, so the machine's load falls on both alike
        for threads in times:
            torch.set_num_threads(threads)
            segmenter.segment(frames[0])
            for frame in frames:
                start = time.perf_counter()
                segmenter.segment(frame)
                times[threads].append((time.perf_counter() - start) * 1000)
    print(f"trained Mask R-CNN, {len(frames)} frames {shape[1]}x{shape[0]}, CPU (ms per frame)")
    for threads, t in times.items():
        t.sort()
        print(f"  {threads} thread(s): median {statistics.median(t):6.1f}, p90 {t[int(0.9 * len(t))]:6.1f}  (target <= 150 ms on 2 threads)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--skip-maskrcnn", action="store_true")
    parser.add_argument("--trained", metavar="CKPT", help="time this trained checkpoint on --images instead")
    parser.add_argument("--images", metavar="DIR", help="a folder of PNG frames (e.g. an exported dataset's valid/)")
    args = parser.parse_args()
    if args.trained:
        trained(args.trained, args.images or ".")
        return
    colour_path(args.repeats)
    reliable_depth(args.repeats)
    if not args.skip_maskrcnn:
        maskrcnn(args.repeats)


if __name__ == "__main__":
    main()
