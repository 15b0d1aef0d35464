"""Simulator speed: render time per frame, base steps per second, the paper's mission's speed factor.

Prints, per profile, the mean wall time of one frame (render + faults), how many
base integration steps run per wall second, and for the paper's open-loop mission
(the vineyard_row tree with the accuracy benchmark's ``paper`` params, as
benchmarks/sim_calibrate.py runs it) its simulated duration, wall time and speed
factor (simulated seconds per wall second; > 1 is faster than real time).

    .venv/bin/python benchmarks/sim_speed.py [--frames 20]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.bench.accuracy import Case, run_mission  # noqa: E402
from vinum_bt.robot.sim import make_sim_robot  # noqa: E402
from vinum_bt.types import Pose2D  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--scenario", default="default_row")
    args = parser.parse_args()
    print(f"{'profile':9s} {'resolution':>10s} {'ms/frame':>9s} {'steps/s':>9s} {'mission sim s':>13s} {'wall s':>7s} {'speed x':>8s}")
    for profile in ("hyqreal", "aliengo"):
        with make_sim_robot(args.scenario, profile) as robot:
            robot.frame()  # warm up
            t0 = time.perf_counter()
            for _ in range(args.frames):
                robot.advance(robot.render_period)
                robot.frame()
            per_frame = (time.perf_counter() - t0) / args.frames
            robot.navigate(Pose2D(100.0, -1.0, 0.0))
            steps0, t0 = robot.steps, time.perf_counter()
            robot.advance(60.0)
            steps_per_s = (robot.steps - steps0) / (time.perf_counter() - t0)
        score = run_mission(Case("vineyard_row", args.scenario, profile), "paper", 0)
        sim, wall = score.duration_s, score.wall_s
        cam = robot.profile.camera
        print(f"{profile:9s} {cam.width:>5d}x{cam.height:<4d} {1000 * per_frame:9.1f} {steps_per_s:9.0f} {sim:13.1f} {wall:7.1f} {sim / wall:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
