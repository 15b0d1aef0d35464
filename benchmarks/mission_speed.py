"""The main job's speed: wall time of the default mission and its speed over real time.

Runs what ``vinum run`` runs with no arguments (trees/vineyard_row.yaml, default_row,
HyQReal) in-process, ``--runs`` times, and prints per run the mission's simulated
duration, its wall time, the speed factor (simulated seconds per wall second) and
the share of wall time spent in the simulator (rendering, base steps) rather than
in the tree and perception. Issue 4's target: the default mission in under 2 minutes wall.

    .venv/bin/python benchmarks/mission_speed.py [--runs 3] [--profile hyqreal]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.robot.sim import make_sim_robot  # noqa: E402
from vinum_bt.runner.context import MissionContext  # noqa: E402
from vinum_bt.runner.loop import Runner  # noqa: E402
from vinum_bt.tree import build_tree, load_tree  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--tree", default="vineyard_row")
    parser.add_argument("--scenario", default="default_row")
    parser.add_argument("--profile", default="hyqreal")
    args = parser.parse_args()
    spec = load_tree(args.tree)
    print(f"{'run':>3s} {'result':>8s} {'vines':>6s} {'sim s':>7s} {'wall s':>7s} {'speed x':>8s} {'in sim':>7s}")
    for seed in range(args.runs):
        with make_sim_robot(args.scenario, args.profile, seed=seed) as robot:
            in_sim = 0.0

            def timed(call):  # wall time inside the simulator (rendering is lazy, in frame())
                def wrapper(*a):
                    nonlocal in_sim
                    t = time.perf_counter()
                    try:
                        return call(*a)
                    finally:
                        in_sim += time.perf_counter() - t

                return wrapper

            robot.advance = timed(robot.advance)  # type: ignore[method-assign]
            robot.frame = timed(robot.frame)  # type: ignore[method-assign]
            context = MissionContext(robot=robot)
            root = build_tree(spec, context)
            start = time.perf_counter()
            result = Runner(root, context, rate_hz=10.0).run()
            wall = time.perf_counter() - start
            score = robot.score().to_dict()
        print(
            f"{seed:3d} {result.reason:>8s} {score['visited']:>3d}/{score['total_vines']:<2d} {result.duration:7.1f} {wall:7.1f} {result.duration / wall:8.1f} {in_sim / wall:6.0%}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
