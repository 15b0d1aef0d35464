"""Calibrate the simulator's error model: the paper's open-loop method, per profile, over seeds.

The paper's method (section III) drives the robot open-loop to goals computed from
the clustered detections: an initial search standing still, Algorithm 1's rolling
average over the detections, the row line from the determinant test (eq. 2), then
for each vine the approach pose at offset d, a walk there on odometry alone, a pause
for pruning and a re-detection before choosing the next closest vine ahead.

This script runs exactly that with the project's own perception (the colour
segmenter, reliable depth, deprojection) and geometry (ClusterFilter, fit_row,
approach_pose) against :class:`vinum_bt.robot.sim.SimRobot`, and reports the
ground-truth arrival error (arm base to the desired point beside the trunk) per
profile, next to the paper's numbers (Aliengo 3.4 +- 2.2 cm, HyQReal 21.5 +- 17.6 cm)
with the ratio sim/paper. The calibration target is every ratio within 0.8-1.2.

    .venv/bin/python benchmarks/sim_calibrate.py --seeds 8
    .venv/bin/python benchmarks/sim_calibrate.py --profiles aliengo --scenario lab_red_balls -o calib.png
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.geometry.approach import approach_pose  # noqa: E402
from vinum_bt.geometry.clustering import ClusterFilter  # noqa: E402
from vinum_bt.geometry.rowfit import fit_row  # noqa: E402
from vinum_bt.perception.pipeline import TrunkDetector, make_detector  # noqa: E402
from vinum_bt.robot.interface import PruneRequest, TaskStatus  # noqa: E402
from vinum_bt.robot.sim import SimRobot, make_sim_robot  # noqa: E402
from vinum_bt.types import RowLine  # noqa: E402

PAPER_CM = {"aliengo": (3.4, 2.2), "hyqreal": (21.5, 17.6)}
TICK = 0.1


def _feed(robot: SimRobot, detector: TrunkDetector, filt: ClusterFilter, frames: int) -> None:
    for _ in range(frames):
        robot.advance(robot.render_period)
        frame = robot.frame()
        if frame is not None:
            filt.update_many(detector.detect(frame))


def _wait(robot: SimRobot, task: object) -> TaskStatus:
    while not task.status().done:  # type: ignore[attr-defined]
        robot.advance(TICK)
    return task.status()  # type: ignore[attr-defined]


def open_loop_mission(robot: SimRobot, detector: TrunkDetector, *, search_frames: int = 10, redetect_frames: int = 4, radius: float = 0.3, min_hits: int = 2) -> None:
    """The paper's mission, open loop, until no confirmed vine is left ahead."""
    prof = robot.profile
    filt = ClusterFilter(radius, min_hits)
    _feed(robot, detector, filt, search_frames)
    fit = fit_row(filt.confirmed(), robot.base_pose())
    if fit is None:
        return
    row: RowLine = fit.working
    visited: set[int] = set()
    for _ in range(4 * max(1, len(robot.layout.targets))):
        pose = robot.base_pose()
        ux, uy = row.direction
        arm = pose.transform_point(*prof.arm_mount)
        here = arm[0] * ux + arm[1] * uy
        ahead = [t for t in filt.confirmed() if t.id not in visited and t.x * ux + t.y * uy > here + 0.3 * robot.scenario.rows.vine_spacing]
        if not ahead:
            break
        track = min(ahead, key=lambda t: t.x * ux + t.y * uy)
        goal = approach_pose(track.id, (track.x, track.y), row, (pose.x, pose.y), prof.approach_offset, prof.arm_mount, prof.arm_side)
        _wait(robot, robot.navigate(goal.goal))
        _wait(robot, robot.prune(PruneRequest(track.id, track.x, track.y)))
        visited.add(track.id)
        _feed(robot, detector, filt, redetect_frames)
        refit = fit_row(filt.confirmed(), robot.base_pose(), previous=row)
        row = refit.working if refit is not None else row


def calibrate(profile: str, scenario: str, seeds: int) -> dict[str, float]:
    """Run the open-loop mission over ``seeds`` seeds; pooled error statistics (cm)."""
    segmenter = "red_balls" if "ball" in scenario else "bark"
    detector = make_detector(segmenter)
    errors: list[float] = []
    visited = total = twice = false = 0
    for seed in tqdm(range(seeds), desc=f"{profile:8s}", leave=False):
        with make_sim_robot(scenario, profile, seed=seed) as robot:
            open_loop_mission(robot, detector)
            report = robot.score()
        errors += report.errors_m
        visited += report.visited
        total += report.total_vines
        twice += len(report.visited_twice)
        false += report.false_vines
    e = 100 * np.asarray(errors)
    return {"mean": float(e.mean()) if e.size else math.nan, "std": float(e.std()) if e.size else math.nan, "n": int(e.size), "visited": visited, "total": total, "twice": twice, "false": false, "errors": e.tolist()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profiles", nargs="+", default=["aliengo", "hyqreal"])
    parser.add_argument("--scenario", default="default_row")
    parser.add_argument("--seeds", type=int, default=6)
    parser.add_argument("-o", "--plot", type=Path, help="write a histogram of the arrival errors")
    args = parser.parse_args()
    results = {p: calibrate(p, args.scenario, args.seeds) for p in args.profiles}
    print(f"scenario {args.scenario}, {args.seeds} seeds, open-loop paper method")
    print(f"{'profile':10s} {'sim mean':>9s} {'sim std':>8s} {'paper':>13s} {'mean ratio':>10s} {'std ratio':>9s} {'visited':>9s} {'twice':>5s} {'false':>5s}")
    for p, r in results.items():
        pm, ps = PAPER_CM.get(Path(p).stem, (math.nan, math.nan))
        print(
            f"{p:10s} {r['mean']:7.1f}cm {r['std']:6.1f}cm {pm:5.1f} ± {ps:4.1f}cm {r['mean'] / pm:10.2f} {r['std'] / ps:9.2f} "
            f"{r['visited']:4d}/{r['total']:<4d} {r['twice']:5d} {r['false']:5d}"
        )
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 3.5), squeeze=False)
        for ax, (p, r) in zip(axes[0], results.items()):
            ax.hist(r["errors"], bins=20, color="tab:blue", alpha=0.8)
            pm, _ = PAPER_CM.get(Path(p).stem, (math.nan, math.nan))
            ax.axvline(pm, c="tab:red", ls="--", label="paper mean")
            ax.axvline(r["mean"], c="k", label="sim mean")
            ax.set_title(f"{p}: {r['mean']:.1f} ± {r['std']:.1f} cm (n={r['n']})")
            ax.set_xlabel("arrival error (cm)")
            ax.legend()
        fig.tight_layout()
        fig.savefig(args.plot)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
