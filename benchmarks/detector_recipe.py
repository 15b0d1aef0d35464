"""What a Mask R-CNN training step and a forward pass cost on this CPU, per recipe choice.

The cost side of "AP per CPU-minute" (docs/perception.md): for each variant, input
size and RoI count, CPU seconds (``time.process_time``, one torch thread, so other
jobs on the machine do not count) per training step of ``--batch`` real images from
a COCO export, and per forward pass of one image at test time. Each is the median
of ``--steps`` after one warm-up step.

    .venv/bin/python benchmarks/detector_recipe.py --coco out/sim [--steps 4]
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from vinum_bt.perception.coco import TRAIN_SPLITS, CocoInstances
from vinum_bt.perception.maskrcnn import build_model
from vinum_bt.perception.train import to_target

RECIPES = (
    ("mobilenet_v3", 320, 64),
    ("mobilenet_v3_lite", 320, 64),
    ("mobilenet_v3_lite", 256, 64),
    ("mobilenet_v3_lite", 416, 64),
    ("mobilenet_v3_lite", 320, 32),
    ("mobilenet_v3_lite", 320, 128),
    ("mobilenet_v3_lite", 320, 512),
)


def _cpu(fn) -> float:
    start = time.process_time()
    fn()
    return time.process_time() - start


def _step(model: torch.nn.Module, optimiser: torch.optim.Optimizer, batch: list) -> None:
    images, targets = zip(*batch)
    loss = sum(model(list(images), list(targets)).values())
    optimiser.zero_grad()
    loss.backward()
    optimiser.step()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--coco", required=True, help="a COCO export (its train/ split is read)")
    parser.add_argument("--steps", type=int, default=4)
    parser.add_argument("--batch", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    dataset = CocoInstances(args.coco, TRAIN_SPLITS)
    cpu = torch.device("cpu")
    batches = [[to_target(dataset[(s * args.batch + k) % len(dataset)], cpu) for k in range(args.batch)] for s in range(args.steps + 1)]
    print(f"{'variant':20}{'min_size':>9}{'RoIs':>6}{'params M':>10}{'train s/step':>14}{'infer s/img':>13}")
    for variant, size, rois in RECIPES:
        torch.manual_seed(0)
        model = build_model(variant, len(dataset.categories) + 1, size, 640)
        model.roi_heads.fg_bg_sampler.batch_size_per_image = rois
        optimiser = torch.optim.AdamW(model.parameters(), lr=1e-4)
        model.train()

        train_times = [_cpu(lambda b=b, m=model, o=optimiser: _step(m, o, b)) for b in batches][1:]
        model.eval()
        with torch.inference_mode():
            infer_times = [_cpu(lambda b=b, m=model: m([b[0][0]])) for b in batches][1:]
        params = sum(p.numel() for p in model.parameters()) / 1e6
        print(f"{variant:20}{size:9d}{rois:6d}{params:10.1f}{statistics.median(train_times):14.2f}{statistics.median(infer_times):13.3f}")


if __name__ == "__main__":
    main()
