"""The default mission over ROS 2 against the same mission in-process, same seed.

In-process: ``trees/vineyard_row.yaml`` on the simulator, as ``vinum run`` runs it.
Over ROS 2: ``vinum sim serve --ros2`` in its own process (camera, tf, odom, /clock,
NavigateToPose, PruneVine over DDS on a private domain) and the same tree here, on
the rclpy adapter with ``use_sim_time``, its tree status published so the server ends
with the mission. Printed per run: vines visited, arrival error mean/std (the paper's
measure, from the true poses), wall time, camera frames published (while the executive
subscribed), received (synced and placed by tf), dropped (for want of tf) and seen (new
frames the mission read), and the camera-to-detection latency (simulated seconds from
a frame's stamp to the tick whose detector first sees it: DDS transport, tf placement
and tick phase together; in-process the simulator renders on demand, so it is 0).
Target (issue 12): all vines, mean error within 1.25x of in-process.

    .venv/bin/python benchmarks/ros2_mission.py [--seed 0] [--scenario default_row] [--profile hyqreal] [--camera-qos reliable]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.events import Fault as FaultEvent  # noqa: E402
from vinum_bt.runner.context import MissionContext  # noqa: E402
from vinum_bt.runner.loop import Runner  # noqa: E402
from vinum_bt.tree import build_tree, load_tree  # noqa: E402


class FrameTap:
    """The robot port with every new frame's age noted when the mission first reads it."""

    def __init__(self, robot: Any) -> None:
        self._robot = robot
        self._last = None
        self.ages: list[float] = []

    def frame(self) -> Any:
        frame = self._robot.frame()
        if frame is not None and frame.stamp != self._last:
            self._last = frame.stamp
            self.ages.append(self._robot.clock.now() - frame.stamp)
        return frame

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)


def _mission(robot: Any, tree: str) -> tuple[Any, float, list[str]]:
    context = MissionContext(robot=robot)  # attaches the adapter (sim: scoring; ROS 2: operator, tree status)
    faults: list[str] = []
    context.events.subscribe(lambda e: faults.append(e.reason) if isinstance(e, FaultEvent) else None)
    root = build_tree(load_tree(tree), context)
    start = time.perf_counter()
    result = Runner(root, context, rate_hz=10.0, max_time=1800.0).run()
    return result, time.perf_counter() - start, faults


def in_process(args: argparse.Namespace) -> dict[str, Any]:
    from vinum_bt.robot.sim import make_sim_robot

    robot = make_sim_robot(args.scenario, args.profile, seed=args.seed)
    try:
        tap = FrameTap(robot)
        result, wall, faults = _mission(tap, args.tree)
        score = robot.score().to_dict()
    finally:
        robot.close()
    return {"result": result.reason, "score": score, "wall": wall, "ages": tap.ages, "published": None, "received": None, "dropped": 0, "faults": faults}


def over_ros2(args: argparse.Namespace, folder: Path) -> dict[str, Any]:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from vinum_bt.robot.ros2.adapter import make_ros2_robot

    server = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "vinum_bt",
            "sim",
            "serve",
            "--ros2",
            "--scenario",
            args.scenario,
            "--profile",
            args.profile,
            "--seed",
            str(args.seed),
            "--out",
            str(folder / "serve"),
        ],
        stdout=open(folder / "serve.log", "w"),
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        overrides = ["-p", "use_sim_time:=true"] + (["-p", f"camera.qos:={args.camera_qos}"] if args.camera_qos else [])
        rclpy.init(args=["ros2_mission", "--ros-args", *overrides], signal_handler_options=SignalHandlerOptions.NO)
        robot = make_ros2_robot(args.profile)
        try:
            tap = FrameTap(robot)
            result, wall, faults = _mission(tap, args.tree)
            received, dropped = robot.frames_received, robot.dropped_frames
        finally:
            robot.close()
            rclpy.try_shutdown()
        server.wait(timeout=120)
    finally:
        if server.poll() is None:
            os.killpg(server.pid, signal.SIGTERM)
            server.wait(timeout=30)
    score = json.loads((folder / "serve" / "score.json").read_text())
    served = json.loads((folder / "serve" / "served.json").read_text())
    return {
        "result": result.reason,
        "score": score,
        "wall": wall,
        "ages": tap.ages,
        "published": served["frames_published"],
        "received": received,
        "dropped": dropped,
        "faults": faults,
    }


def _row(name: str, r: dict[str, Any]) -> str:
    s, ages = r["score"], r["ages"]
    latency = f"{1000 * statistics.mean(ages):6.0f} / {1000 * max(ages):5.0f}" if ages else "     -"
    published, received = ("-" if r[k] is None else str(r[k]) for k in ("published", "received"))
    return (
        f"{name:<11s} {r['result']:>8s} {s['visited']:>3d}/{s['total_vines']:<2d} {100 * s['mean_m']:6.2f} {100 * s['std_m']:6.2f}"
        f" {r['wall']:7.1f} {published:>6s} {received:>6s} {r['dropped']:>5d} {len(ages):>5d}   {latency}"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tree", default="vineyard_row")
    parser.add_argument("--scenario", default="default_row")
    parser.add_argument("--profile", default="hyqreal")
    parser.add_argument("--camera-qos", choices=("sensor_data", "reliable"), help="the adapter's camera QoS (default: the interface file's)")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"{args.tree} on {args.scenario} / {args.profile}, seed {args.seed}, camera QoS {args.camera_qos or 'from the interface file'}", flush=True)
    local = in_process(args)
    with tempfile.TemporaryDirectory(prefix="vinum-ros2-bench-") as tmp:
        ros = over_ros2(args, Path(tmp))
    print(f"{'':<11s} {'result':>8s} {'vines':>5s} {'mean':>6s} {'std':>6s} {'wall s':>7s} {'pub':>6s} {'recv':>6s} {'drop':>5s} {'seen':>5s}   latency ms mean / max")
    print(_row("in-process", local))
    print(_row("ROS 2", ros))
    for name, r in (("in-process", local), ("ROS 2", ros)):
        if r["faults"]:
            print(f"{name}: {len(r['faults'])} fault event(s), the last: {r['faults'][-1]}")
    ratio = ros["score"]["mean_m"] / local["score"]["mean_m"] if local["score"]["mean_m"] else float("nan")
    all_vines = ros["score"]["visited"] == ros["score"]["total_vines"]
    print(f"mean error ROS 2 / in-process: {ratio:.2f}x (target <= 1.25x); all vines over ROS 2: {all_vines}")
    return 0 if ros["result"] == "success" and all_vines and ratio <= 1.25 else 1


if __name__ == "__main__":
    sys.exit(main())
