"""Shared set-up of the ROS 2 tests: a private DDS domain, the interfaces, and processes cleaned up.

Importing this module puts the test process (and every process it starts) on its own
``ROS_DOMAIN_ID`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so tests of
several checkouts on one machine never see each other's graphs. :func:`ros_or_skip`
skips only where rclpy is not installed; a missing interface build is an error (it
names the command that fixes it), not a skip.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

FIXTURES = Path(__file__).parent / "fixtures" / "ros2"


def ros_or_skip():
    """rclpy, with nav2_msgs/tf2_msgs/vinum_interfaces importable; skips only when rclpy is absent."""
    try:
        import rclpy
    except ImportError as exc:
        pytest.skip(f"rclpy is not installed ({exc}): pip install '.[ros]' && vinum ros2 build-interfaces", allow_module_level=True)
    from vinum_bt.robot.ros2.workspace import activate

    activate()
    return rclpy


def wait_for(predicate, timeout: float, what: str, step: float = 0.05) -> None:
    """Poll ``predicate`` until true; fail the test naming ``what`` after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(step)
    pytest.fail(f"timed out after {timeout:g} s waiting for {what}")


class Processes:
    """``vinum`` subprocesses of one test, each in its own session; all ended at teardown."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.started: list[subprocess.Popen] = []

    def start(self, name: str, *argv: str) -> subprocess.Popen:
        log = open(self.folder / f"{name}.log", "w")
        proc = subprocess.Popen([sys.executable, "-m", "vinum_bt", *argv], stdout=log, stderr=subprocess.STDOUT, cwd=self.folder, start_new_session=True)
        log.close()
        proc.log_path = self.folder / f"{name}.log"  # type: ignore[attr-defined]
        self.started.append(proc)
        return proc

    @staticmethod
    def output(proc: subprocess.Popen) -> str:
        return proc.log_path.read_text()  # type: ignore[attr-defined]

    def stop_all(self) -> None:
        for proc in self.started:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for proc in self.started:
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)


class Listener:
    """A third ROS 2 process's view (the test's own node): tree status, odometry, Nav2's and the arm's goal status, pause."""

    def __init__(self, rclpy) -> None:
        import json

        from action_msgs.msg import GoalStatusArray
        from nav2_msgs.action import NavigateToPose
        from nav_msgs.msg import Odometry
        from rclpy import qos
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String
        from std_srvs.srv import SetBool

        self._rclpy = rclpy
        self._owns = not rclpy.ok()
        if self._owns:
            rclpy.init()
        self.node = rclpy.create_node("vinum_test_listener")
        self.statuses: list[dict] = []
        self.odom: list[tuple[float, float, float]] = []  # (stamp, x, y)
        self.goal_states: set[int] = set()
        latched = qos.QoSProfile(depth=1, durability=qos.DurabilityPolicy.TRANSIENT_LOCAL, reliability=qos.ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(String, "tree_status", lambda m: self.statuses.append(json.loads(m.data)), latched)
        self.node.create_subscription(Odometry, "odom", self._on_odom, 10)
        self.node.create_subscription(GoalStatusArray, "navigate_to_pose/_action/status", self._on_goals, 10)
        self.node.create_subscription(GoalStatusArray, "prune_vine/_action/status", self._on_prunes, 10)
        self.node.create_subscription(NavigateToPose.Impl.FeedbackMessage, "navigate_to_pose/_action/feedback", self._on_feedback, 10)
        self.pause_client = self.node.create_client(SetBool, "pause")
        self._SetBool = SetBool
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._executor.spin, daemon=True)
        self._thread.start()

    def _on_odom(self, msg) -> None:
        s = msg.header.stamp
        self.odom.append((s.sec + 1e-9 * s.nanosec, msg.pose.pose.position.x, msg.pose.pose.position.y))

    def _on_goals(self, msg) -> None:
        self.executing = any(g.status == 2 for g in msg.status_list)
        self.goal_states.update(g.status for g in msg.status_list)

    def _on_prunes(self, msg) -> None:
        self.pruning = any(g.status == 2 for g in msg.status_list)

    def _on_feedback(self, msg) -> None:
        self.remaining = float(msg.feedback.distance_remaining)

    executing = False
    pruning = False
    remaining = 0.0  # Nav2's distance_remaining in the latest navigate feedback (m)

    def set_paused(self, paused: bool, timeout: float = 20.0) -> str:
        wait_for(lambda: self.pause_client.service_is_ready(), timeout, "the pause service")
        request = self._SetBool.Request()
        request.data = paused
        future = self.pause_client.call_async(request)
        wait_for(future.done, timeout, "the pause service's answer")
        return future.result().message

    def close(self) -> None:
        self._executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()
        if self._owns:
            self._rclpy.try_shutdown()
