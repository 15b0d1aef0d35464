"""``vinum detect --bag BAG``: find the vines in a recorded rosbag2, offline.

Reads a rosbag2 (MCAP or sqlite3; a folder, ``.mcap`` or ``.db3``) of a robot's
colour, aligned depth, camera_info and tf, runs the trunk detector over every
synced frame, merges the detections with the mission's clustering filter and fits
the row, then prints the vines found (and with ``-o plot.png`` plots them over the
camera's path). The bag's topics come from ``config/ros2/<profile>.yaml``.

    vinum detect --bag trial.mcap --profile aliengo -o vines.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vinum_bt.cli.argtypes import number
from vinum_bt.errors import VinumError

__all__ = ["register", "detect_command"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum detect``."""
    p = subparsers.add_parser(
        "detect", help="find the vines in a recorded rosbag2 (offline perception + filter + row fit)", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--bag", type=Path, required=True, help="rosbag2 folder, .mcap or .db3 file")
    p.add_argument("--profile", default="hyqreal", help="robot profile (its config/ros2 file names the topics; default hyqreal)")
    p.add_argument("--ros-params", type=Path, help="another ROS 2 interface file for the topics")
    p.add_argument("--segmenter", default="bark", help="segmenter (bark, red_balls, maskrcnn; default bark)")
    p.add_argument("--radius", type=number(float, positive=True, high=10.0), default=0.3, help="clustering radius r in metres (default 0.3)")
    p.add_argument("--min-hits", type=number(int, low=1, high=10**6), default=2, help="detections a track needs to be confirmed (default 2)")
    p.add_argument("-o", "--output", type=Path, help="write a plot of the vines and row (PNG)")
    p.set_defaults(func=detect_command)


def _plot(found: object, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    dets = found.detections  # type: ignore[attr-defined]
    if dets:
        ax.scatter([d.x for d in dets], [d.y for d in dets], s=4, c="tab:orange", alpha=0.4, label="detections")
    for t in found.tracks:  # type: ignore[attr-defined]
        ax.scatter([t.x], [t.y], s=80, c="tab:green" if t.confirmed else "tab:grey", edgecolors="k")
        ax.annotate(str(t.id), (t.x, t.y), textcoords="offset points", xytext=(5, 5))
    path_xy = found.path  # type: ignore[attr-defined]
    ax.plot([p.x for p in path_xy], [p.y for p in path_xy], "b-", lw=1, label="camera path")
    if found.row is not None:  # type: ignore[attr-defined]
        row = found.row.working  # type: ignore[attr-defined]
        (px, py), (dx, dy) = row.point, row.direction
        ax.plot([px - 10 * dx, px + 10 * dx], [py - 10 * dy, py + 10 * dy], "k--", lw=1, label=f"row ({row.method})")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map)")
    ax.set_ylabel("y (m, map)")
    ax.set_title(f"{len(found.confirmed)} vines confirmed")  # type: ignore[attr-defined]
    ax.legend(loc="best")
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    except OSError as exc:
        raise VinumError(f"cannot write plot {path}: {exc}", hint="check the folder exists") from None
    finally:
        plt.close(fig)


def detect_command(args: argparse.Namespace) -> int:
    """Run ``vinum detect``; exit 0 when at least one vine was confirmed, 1 otherwise."""
    from tqdm import tqdm

    from vinum_bt.geometry.offline import find_vines
    from vinum_bt.perception.pipeline import make_detector
    from vinum_bt.robot.replay import make_replay_robot

    if args.radius <= 0 or args.min_hits < 0:
        raise VinumError("--radius must be positive and --min-hits non-negative", hint="e.g. --radius 0.3 --min-hits 2")
    robot = make_replay_robot(args.bag, args.profile, args.ros_params)
    try:
        frames = tqdm(robot.frames(), desc="frames", unit="frame")
        found = find_vines(frames, make_detector(args.segmenter), radius=args.radius, min_hits=args.min_hits)
    finally:
        robot.close()
    if found.frames == 0:
        raise VinumError(
            f"no synced camera frames in {args.bag} (dropped for missing tf: {robot.skipped_frames})",
            hint="the bag needs colour, depth and camera_info with matching stamps, and tf to the map frame",
        )
    print(f"{found.frames} frames, {len(found.detections)} detections, {len(found.tracks)} tracks, {len(found.confirmed)} vines confirmed")
    for t in found.confirmed:
        print(f"  vine {t.id:3d}  x={t.x:8.3f}  y={t.y:8.3f}  hits={t.hits:3d}  spread={t.spread:.3f} m")
    if found.row is not None:
        row = found.row.working
        print(
            f"row ({row.method}): point ({row.point[0]:.3f}, {row.point[1]:.3f}) direction ({row.direction[0]:.3f}, {row.direction[1]:.3f}) "
            f"side {row.side}, {len(row.inlier_ids)} vines, residual {row.residual:.3f} m"
        )
    else:
        print("row: not fitted (too few vines in line)")
    if args.output is not None:
        _plot(found, args.output)
        print(f"plot: {args.output}")
    return 0 if found.confirmed else 1
