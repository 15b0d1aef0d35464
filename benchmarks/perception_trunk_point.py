"""Which trunk-point method locates simulated trunks best? (issue 5, item 3)

Renders the ``default_row`` vineyard from random poses beside the row (HyQReal's ZED,
672x376), once with every camera fault on and once with noise off, and for every
fully visible vine compares each trunk-point method's map position with the true
trunk axis. Masks come from the ``bark`` colour segmenter (what runs) and from the
simulator's ground-truth segmentation (the method alone). Prints the median, mean
and 90th percentile error per method and range band, and writes a plot.

    .venv/bin/python benchmarks/perception_trunk_point.py [--frames 40] [--out out/perception]
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from vinum_bt.perception.config import TrunkPointConfig
from vinum_bt.perception.pipeline import TrunkDetector, make_segmenter
from vinum_bt.perception.segmenter import Instance, box_of_mask
from vinum_bt.perception.trunk_point import METHODS
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.labels import KINDS, decode
from vinum_bt.types import Pose2D

BANDS = ((1.0, 2.0), (2.0, 3.0), (3.0, 5.0))


def truth_instances(segmentation: np.ndarray) -> list[Instance]:
    kinds, ids = decode(segmentation)
    vine = kinds == KINDS.index("vine")
    out = []
    for vine_id in np.unique(ids[vine]):
        mask = vine & (ids == vine_id)
        if mask.sum() >= 30:
            out.append(Instance(mask, box_of_mask(mask), 1.0, "trunk"))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="out/perception")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    segmenter = make_segmenter("bark")
    detectors = {(m, corr): TrunkDetector(segmenter, TrunkPointConfig(method=m, axis_correction=corr)) for m in METHODS for corr in (True, False)}
    errors: dict[tuple, list[float]] = defaultdict(list)
    for noise in (False, True):
        robot = make_sim_robot("default_row", "hyqreal", seed=args.seed, noise=noise)
        vines = [t for t in robot.layout.targets if t.kind == "vine"]
        for _ in tqdm(range(args.frames), desc=f"noise {'on' if noise else 'off'}"):
            pose = Pose2D(float(rng.uniform(-1.5, 5.0)), float(-rng.uniform(0.7, 1.5)), float(rng.normal(0.0, 0.2)))
            frame = robot.camera.capture(pose, pose, 1.0)
            cam = frame.T_map_camera[:3, 3]
            for masks, instances in (("bark", segmenter.segment(frame.rgb)), ("truth", truth_instances(frame.segmentation))):
                for (method, corr), detector in detectors.items():
                    for det in detector.locate(frame, instances):
                        vine = min(vines, key=lambda v: math.hypot(v.x - det.x, v.y - det.y))
                        rng_m = math.hypot(vine.x - cam[0], vine.y - cam[1])
                        band = next((b for b in BANDS if b[0] <= rng_m < b[1]), None)
                        if band is not None:
                            errors[(noise, masks, method, corr, band)].append(math.hypot(vine.x - det.x, vine.y - det.y))
        robot.close()

    print(f"\ntrunk-point error against the true trunk axis (cm), {args.frames} frames per noise setting")
    print(f"{'noise':6}{'masks':7}{'method':15}{'axis':6}" + "".join(f"{f'{lo:.0f}-{hi:.0f} m med/mean/p90 (n)':>30}" for lo, hi in BANDS))
    for key in sorted({k[:4] for k in errors}):
        cells = []
        for band in BANDS:
            e = np.array(errors.get((*key, band), [])) * 100
            cells.append(f"{np.median(e):6.2f} {e.mean():6.2f} {np.percentile(e, 90):6.2f} ({len(e):3d})" if len(e) else f"{'-':>28}")
        noise, masks, method, corr = key
        print(f"{'on' if noise else 'off':6}{masks:7}{method:15}{'yes' if corr else 'no':6}" + "".join(f"{c:>30}" for c in cells))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, noise in zip(axes, (False, True)):
        for method in METHODS:
            med = [np.median(np.array(errors.get((noise, "bark", method, True, b), [np.nan])) * 100) for b in BANDS]
            ax.plot([f"{lo:.0f}-{hi:.0f} m" for lo, hi in BANDS], med, marker="o", label=method)
        ax.set_title(f"bark masks, axis correction, noise {'on' if noise else 'off'}")
        ax.set_xlabel("range to trunk")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("median error (cm)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(out / "trunk_point.png", dpi=100)
    print(f"\nplot: {out / 'trunk_point.png'}")


if __name__ == "__main__":
    main()
