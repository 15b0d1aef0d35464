"""Bark shades frame by frame: which trunks each colour segmenter finds, and what else.

    .venv/bin/python benchmarks/bark_shades.py                 # bark, bark_robust, bark_robust without adapt
    .venv/bin/python benchmarks/bark_shades.py --seeds 1 --segmenters bark_robust
    .venv/bin/python benchmarks/bark_shades.py --segmenters bark_robust bark_robust:no_ground   # what the grass-coloured ranges add

Renders 6 frames along a 6-vine ``default_row`` variant (6 clutter stakes, seeds 0..N-1)
per bark shade or weather, the robot placed every metre down its path, and runs each
segmenter over the frames in order (an adaptive one learns from the first of them, as
on a mission), each frame's depth telling it which pixels stand clear of the ground
(``above_ground`` ranges, as in the trunk detector). A trunk counts as found in a frame when an instance lies mostly on it (the
simulator's ground-truth segmentation), among the trunks showing at least 300 pixels;
any other instance is a false one, counted by what it lies on (stakes are bark-coloured
on purpose: only the row fit can reject them). Prints found/visible and the false
instances per shade and segmenter.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from vinum_bt.frames import RGBDFrame  # noqa: E402
from vinum_bt.perception.colour import ColourSegmenter  # noqa: E402
from vinum_bt.perception.pipeline import make_segmenter, segment_frame  # noqa: E402
from vinum_bt.perception.segmenter import Segmenter  # noqa: E402
from vinum_bt.robot.sim import make_sim_robot  # noqa: E402
from vinum_bt.robot.sim.labels import KINDS, decode  # noqa: E402
from vinum_bt.robot.sim.variants import write_variant  # noqa: E402
from vinum_bt.types import Pose2D  # noqa: E402

FOG = {"fog": {"density": 0.25, "dropout": 0.8}, "light": 0.8}
SHADES = {
    "brown": {"trunk": {"colour": [110, 75, 40], "colour_jitter": 8}},
    "grey": {"trunk": {"colour": [118, 104, 92], "colour_jitter": 12}},
    "greybrown": {"trunk": {"colour": [112, 98, 86], "colour_jitter": 12}},
    "lichen": {"trunk": {"colour": [104, 108, 88], "colour_jitter": 8}},  # grey with a green-yellow cast: the grass's hue
    "dark": {"trunk": {"colour": [72, 50, 32], "colour_jitter": 10}},
    "darkgrey": {"trunk": {"colour": [84, 76, 68], "colour_jitter": 10}},
    "fog": {"weather": FOG},
    "low_light": {"weather": {"light": 0.45}},
    "grey_fog": {"trunk": {"colour": [118, 104, 92], "colour_jitter": 12}, "weather": FOG},
}
VINE = KINDS.index("vine")


def frames(changes: dict, seed: int, folder: Path) -> list[RGBDFrame]:
    """Six frames from poses down the row of the variant (with the simulator's segmentation)."""
    path = write_variant(folder / "shade.yaml", "default_row", {"rows": {"vines": 6}, "clutter": {"count": 6, "offset": [0.45, 1.2]}, **changes})
    robot = make_sim_robot(path, "hyqreal", seed=seed)
    out = []
    for x in (-1.5, -0.5, 0.5, 1.5, 2.5, 3.5):
        robot.place(Pose2D(x, -1.0, 0.0))
        robot.advance(0.3)
        frame = robot.frame()
        assert frame is not None and frame.segmentation is not None
        out.append(frame)
    robot.close()
    return out


def score(segmenter: Segmenter, shots: list[RGBDFrame]) -> tuple[int, int, dict[str, int]]:
    """Trunks found, trunks visible, false instances by what they lie on."""
    found = visible = 0
    false: dict[str, int] = {}
    for frame in shots:
        assert frame.segmentation is not None
        kinds, ids = decode(frame.segmentation)
        vine = kinds == VINE
        shown = {int(i) for i in np.unique(ids[vine]) if np.count_nonzero(vine & (ids == i)) >= 300}
        hit = set()
        for inst in segment_frame(segmenter, frame):
            kind = int(np.bincount(kinds[inst.mask], minlength=len(KINDS)).argmax())
            if kind == VINE:
                hit.add(int(np.bincount(ids[inst.mask & vine] + 1).argmax()) - 1)
            else:
                false[KINDS[kind]] = false.get(KINDS[kind], 0) + 1
        visible += len(shown)
        found += len(shown & hit)
    return found, visible, false


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=2, help="seeds 0..N-1 per shade (default 2)")
    parser.add_argument(
        "--segmenters",
        nargs="+",
        default=["bark", "bark_robust", "bark_robust:no_adapt"],
        help="configured names; NAME:no_adapt turns learning off, NAME:no_ground leaves its above_ground ranges out",
    )
    args = parser.parse_args()

    def make(name: str) -> Segmenter:
        base, _, mode = name.partition(":")
        seg = make_segmenter(base)
        if not isinstance(seg, ColourSegmenter) or not mode:
            return seg
        if mode == "no_adapt":
            return ColourSegmenter(dataclasses.replace(seg.config, adapt=False), name=name)
        return ColourSegmenter(dataclasses.replace(seg.config, ranges=tuple(r for r in seg.config.ranges if not r.above_ground)), name=name)

    print("| shade | " + " | ".join(args.segmenters) + " |")
    print("|---|" + "---|" * len(args.segmenters))
    with tempfile.TemporaryDirectory() as tmp:
        for shade, changes in SHADES.items():
            shots = [shot for seed in range(args.seeds) for shot in frames(changes, seed, Path(tmp))]
            cells = []
            for name in args.segmenters:
                # one segmenter per seed's run of frames: it learns the row it sees
                per_seed = [score(make(name), shots[6 * s : 6 * s + 6]) for s in range(args.seeds)]
                found, visible = sum(p[0] for p in per_seed), sum(p[1] for p in per_seed)
                false: dict[str, int] = {}
                for p in per_seed:
                    for k, v in p[2].items():
                        false[k] = false.get(k, 0) + v
                cells.append(f"{found}/{visible}, false {', '.join(f'{v} {k}' for k, v in sorted(false.items())) or '0'}")
            print(f"| {shade} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
