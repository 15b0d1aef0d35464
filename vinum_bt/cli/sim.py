"""``vinum sim``: look at the simulated vineyards, make training data, serve them as a ROS 2 robot.

    vinum sim export-dataset --scenario default_row --images 200 out/dataset/
    vinum sim export-dataset --randomise --images 600 --valid 60 --held-out 40 out/sim/
    vinum sim show --scenario curved_row -o top.png [--frame frame.png]
    vinum sim serve --ros2 [--scenario S] [--profile P] [--seed N] [--rate-factor F]

``export-dataset`` writes COCO instance segmentation (RGB PNGs, masks from pybullet's
segmentation buffer, categories trunk and ball) that ``vinum detector train --coco``
reads; ``--scenario`` and ``--profile`` may be repeated (one dataset from several).
With ``--randomise`` the worlds are domain-randomised (bark, trunks, clutter, light,
sky, ground, fog, camera; docs/perception.md) and OUT gets ``train/``, ``valid/``
(the same distribution, other seeds) and ``heldout/CONDITION/`` for each held-out
condition (unseen_bark, dense_clutter, fog, low_light, close_spacing). ``show`` draws
the scenario from above (vines, clutter, the robot's start) and, with ``--frame``, saves what the robot's camera sees from there (colour and depth).
``serve --ros2`` runs the vineyard as a ROS 2 robot (camera, tf, odom, /clock, Nav2's
NavigateToPose and the PruneVine action; docs/ros2.md) for ``vinum run --robot ros2``
in another terminal; when that mission ends (or on Ctrl-C) it prints the paper's
measure from the true poses and writes score.json, score.png and served.json (every
goal the servers saw, with how it ended, and the frames published) to --out.
Exit codes: 0 when the mission ended in SUCCESS, 1 otherwise, 130 on Ctrl-C/SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from vinum_bt.cli.argtypes import SEED, positive
from vinum_bt.errors import VinumError

__all__ = ["register"]


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _add_world(parser: argparse.ArgumentParser, many: bool = False) -> None:
    if many:
        parser.add_argument("--scenario", action="append", help="scenario name in config/scenarios or a path; repeat for several (default: default_row)")
        parser.add_argument("--profile", action="append", help="robot profile name or path; repeat for several (default: hyqreal; with --randomise hyqreal and aliengo)")
    else:
        parser.add_argument("--scenario", default="default_row", help="scenario name in config/scenarios or a path (default: default_row)")
        parser.add_argument("--profile", default="hyqreal", help="robot profile name in config/robots or a path (default: hyqreal)")
    parser.add_argument("--seed", type=SEED, default=0, help="seed of the layout jitter and the sensor noise (default: 0)")


def _export(args: argparse.Namespace) -> int:
    from contextlib import ExitStack

    from vinum_bt.robot.sim import make_sim_robot

    scenarios = args.scenario or ["default_row"]
    profiles = args.profile or (["hyqreal", "aliengo"] if args.randomise else ["hyqreal"])
    if args.randomise:
        from vinum_bt.robot.sim.dataset import randomised_splits

        for path, count in randomised_splits(args.out, scenarios, profiles, args.images, valid=args.valid, held_out=args.held_out, seed=args.seed, per_world=args.per_world):
            print(f"wrote {count} images and {path}")
        return 0
    if args.valid or args.held_out:
        raise VinumError("--valid and --held-out need --randomise", hint="add --randomise, or export a second folder with another --seed")
    from vinum_bt.robot.sim.dataset import export_dataset

    with ExitStack() as stack:
        robots = [stack.enter_context(make_sim_robot(s, p, seed=args.seed)) for s in scenarios for p in profiles]
        path = export_dataset(robots, args.out, args.images, seed=args.seed)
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


def _serve(args: argparse.Namespace) -> int:
    import json

    from vinum_bt.robot.ros2.config import load_ros2_config
    from vinum_bt.robot.ros2.simserver import SimServer
    from vinum_bt.robot.sim import make_sim_robot

    if not args.ros2:
        raise VinumError("vinum sim serve needs --ros2 (ROS 2 is the transport it serves on)", hint="vinum sim serve --ros2")
    out_dir = args.out or Path("runs") / f"serve-{time.strftime('%Y%m%d-%H%M%S')}"
    robot = make_sim_robot(args.scenario, args.profile, seed=args.seed)
    try:
        config = load_ros2_config(args.ros_params or robot.profile.name)
        server = SimServer(robot, config, rate_factor=args.rate_factor)
        previous = {sig: signal.signal(sig, lambda *_: server.stop()) for sig in (signal.SIGINT, signal.SIGTERM)}
        print(f"serving {args.scenario} as a ROS 2 {robot.profile.name} (rate factor {args.rate_factor:g}); Ctrl-C ends", file=sys.stderr, flush=True)
        try:
            reason = server.run(max_time=args.max_time)
        finally:
            server.close()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        score = robot.score()
        out_dir.mkdir(parents=True, exist_ok=True)
        score.write(out_dir)
        served = {"ended": reason, "tree_status": server.tree_status, "sim_time_s": robot.clock.now(), "frames_published": server.frames_published, "goals": server.goals}
        (out_dir / "served.json").write_text(json.dumps(served, indent=1) + "\n")
    finally:
        robot.close()
    ended: dict[str, dict[str, int]] = {"navigate": {}, "prune": {}}
    for goal in server.goals:
        ended[goal["kind"]][goal["status"]] = ended[goal["kind"]].get(goal["status"], 0) + 1
    print(f"served {robot.clock.now():.1f} s simulated; ended: {reason} (tree {server.tree_status or 'never seen'})")
    for kind, counts in ended.items():
        print(f"{kind} goals: " + (", ".join(f"{n} {status}" for status, n in sorted(counts.items())) or "none"))
    print(score.table())
    print(f"score: {out_dir / 'score.json'}")
    if reason == "interrupted":
        return 130
    return 0 if server.tree_status == "SUCCESS" else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum sim export-dataset`` and ``vinum sim show``."""
    sim = subparsers.add_parser(
        "sim", help="the simulated vineyard: show scenarios, export training data", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", parser_class=type(sim))
    export = sub.add_parser("export-dataset", help="render COCO instance-segmentation data (trunks, balls)")
    _add_world(export, many=True)
    export.add_argument("--images", type=_count, required=True, help="how many (training) images to render")
    export.add_argument("--randomise", action="store_true", help="domain-randomised worlds; OUT gets train/ (and valid/, heldout/)")
    export.add_argument("--valid", type=int, default=0, help="with --randomise: also this many in-distribution images in valid/ (default 0)")
    export.add_argument("--held-out", type=int, default=0, help="with --randomise: also this many images per held-out condition in heldout/NAME/ (default 0)")
    export.add_argument("--per-world", type=_count, default=4, help="with --randomise: images per randomised world (default 4)")
    export.add_argument("out", type=Path, metavar="OUT", help="output folder (images/ and annotations.json; splits with --randomise)")
    export.set_defaults(func=_export)
    show = sub.add_parser("show", help="draw a scenario from above; optionally save the camera's view")
    _add_world(show)
    show.add_argument("-o", "--output", type=Path, default=Path("top.png"), help="top-down PNG (default: top.png)")
    show.add_argument("--frame", type=Path, help="also save the camera's colour | depth view from the start pose")
    show.set_defaults(func=_show)
    serve = sub.add_parser("serve", help="serve the simulated vineyard as a ROS 2 robot (vinum run --robot ros2 drives it)")
    _add_world(serve)
    serve.add_argument("--ros2", action="store_true", help="serve over ROS 2 (camera, tf, odom, /clock, NavigateToPose, PruneVine)")
    serve.add_argument("--rate-factor", type=positive(float), default=1.0, help="simulated seconds per wall second (default 1)")
    serve.add_argument("--max-time", type=positive(float), help="stop after this many simulated seconds")
    serve.add_argument("--ros-params", type=Path, help="ROS 2 interface file (default config/ros2/<profile>.yaml)")
    serve.add_argument("--out", type=Path, help="folder for score.json, score.png, served.json (default runs/serve-<time>)")
    serve.set_defaults(func=_serve)
