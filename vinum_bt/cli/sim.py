"""``vinum sim``: look at the simulated vineyards and make training data from them.

    vinum sim export-dataset --scenario default_row --images 200 out/dataset/
    vinum sim show --scenario curved_row -o top.png [--frame frame.png]

``export-dataset`` writes COCO instance segmentation (RGB PNGs, masks from pybullet's
segmentation buffer, categories trunk and ball) that ``vinum detector train --coco``
reads. ``show`` draws the scenario from above (vines, clutter, the robot's start) and,
with ``--frame``, saves what the robot's camera sees from there (colour and depth).
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _add_world(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenario", default="default_row", help="scenario name in config/scenarios or a path (default: default_row)")
    parser.add_argument("--profile", default="hyqreal", help="robot profile name in config/robots or a path (default: hyqreal)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the layout jitter and the sensor noise (default: 0)")


def _export(args: argparse.Namespace) -> int:
    from vinum_bt.robot.sim import make_sim_robot
    from vinum_bt.robot.sim.dataset import export_dataset

    with make_sim_robot(args.scenario, args.profile, seed=args.seed) as robot:
        path = export_dataset(robot, args.out, args.images, seed=args.seed)
    print(f"wrote {args.images} images and {path}")
    return 0


def _show(args: argparse.Namespace) -> int:
    import cv2
    import numpy as np

    from vinum_bt.robot.sim import make_sim_robot

    with make_sim_robot(args.scenario, args.profile, seed=args.seed) as robot:
        robot.score().plot(args.output)
        print(f"wrote {args.output}")
        if args.frame:
            frame = robot.frame()
            assert frame is not None
            depth = np.nan_to_num(frame.depth, nan=0.0)
            scaled = np.clip(255.0 * depth / robot.profile.camera.depth_max, 0, 255).astype(np.uint8)
            coloured = cv2.applyColorMap(scaled, cv2.COLORMAP_TURBO)
            coloured[depth == 0] = 0
            side = np.hstack([cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), coloured])
            Path(args.frame).parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(args.frame), side)
            print(f"wrote {args.frame} (colour | depth, black = no depth)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum sim export-dataset`` and ``vinum sim show``."""
    sim = subparsers.add_parser("sim", help="the simulated vineyard: show scenarios, export training data", description=__doc__)
    sub = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", parser_class=type(sim))
    export = sub.add_parser("export-dataset", help="render COCO instance-segmentation data (trunks, balls)")
    _add_world(export)
    export.add_argument("--images", type=_count, required=True, help="how many images to render")
    export.add_argument("out", type=Path, metavar="OUT", help="output folder (images/ and annotations.json)")
    export.set_defaults(func=_export)
    show = sub.add_parser("show", help="draw a scenario from above; optionally save the camera's view")
    _add_world(show)
    show.add_argument("-o", "--output", type=Path, default=Path("top.png"), help="top-down PNG (default: top.png)")
    show.add_argument("--frame", type=Path, help="also save the camera's colour | depth view from the start pose")
    show.set_defaults(func=_show)
