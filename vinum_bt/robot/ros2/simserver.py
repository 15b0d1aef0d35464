"""The simulated vineyard served as a ROS 2 robot: what ``vinum sim serve --ros2`` runs.

One rclpy node (``vinum_sim``) puts the pybullet robot (:mod:`vinum_bt.robot.sim`, with
the scenario's faults) on a ROS 2 graph with the interface a real robot of that profile
has (``config/ros2/<robot>.yaml``):

* ``/clock``: simulated time (run the executive with ``use_sim_time``), advanced at
  ``rate_factor`` times the wall clock (slower when the CPU cannot keep up: everything
  is stamped with simulated time, so results do not change);
* the camera (colour, aligned depth, camera_info) in the robot's encodings, at the
  simulator's render rate, stamped with the capture time; a ``camera_stop`` fault
  simply stops publishing;
* ``tf``: ``odom -> base_link`` from the simulator's drifting odometry (the robot's own
  estimate, never ground truth) at every step; ``tf_static``: ``map -> odom`` (identity:
  no localisation corrects the drift) and the camera mount ``base_link -> camera``;
  ``odom``: nav_msgs/Odometry;
* a ``nav2_msgs/NavigateToPose`` action server with Nav2 Jazzy's semantics: feedback
  (current pose, distance remaining, navigation time), cancel, pre-emption (a new goal
  aborts the running one with an empty result, as Nav2's ``SimpleActionServer`` does), and
  aborts with the error code of the Nav2 behaviour-tree node that would fail --
  ``FollowPath`` 105 FAILED_TO_MAKE_PROGRESS when the base is stuck (Nav2's progress
  checker: less than ``progress_radius`` in ``progress_time``) or out of time,
  ``ComputePathToPose`` 208 NO_VALID_PATH when the goal is refused (``goal_abort``);
* a ``vinum_interfaces/PruneVine`` action server with the profile's pruning duration
  and failures (each goal is the simulator's arrival, scored from the true pose).

Every goal is journalled (:attr:`SimServer.goals`), and the camera frames published while
someone subscribed counted (:attr:`SimServer.frames_published`). The run ends when the executive's
tree status (``tree_status``) reports SUCCESS or FAILURE, at ``max_time``, or when
:meth:`SimServer.stop` is called (SIGINT/SIGTERM); the CLI then prints the paper's
measure and writes score.json/score.png.

Threads: the simulator (pybullet) is touched only by the thread that calls
:meth:`SimServer.run`; action callbacks run on executor threads and hand their calls to
it through a queue.
"""

from __future__ import annotations

import json
import math
import queue
import sys
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vinum_bt.robot.interface import PruneRequest
from vinum_bt.robot.ros2 import mapping as m
from vinum_bt.robot.ros2.config import Ros2Config
from vinum_bt.robot.ros2.simbag import pose_matrix
from vinum_bt.tasks import TaskStatus

__all__ = ["SimServer", "NO_VALID_PATH", "FAILED_TO_MAKE_PROGRESS"]

#: nav2_msgs/action/ComputePathToPose result code (Jazzy): no path to the goal
NO_VALID_PATH = 208
#: nav2_msgs/action/FollowPath result code (Jazzy): the progress checker gave up
FAILED_TO_MAKE_PROGRESS = 105
_ARM_FAULT, _ARM_CANCELLED = 3, 4  # vinum_interfaces/action/PruneVine result codes
_POLL = 0.05  # wall seconds between an action's looks at its task


class SimServer:
    """The simulator as a ROS 2 node (see the module docstring)."""

    def __init__(self, robot: Any, config: Ros2Config, *, rate_factor: float = 1.0, step: float = 0.05, progress_radius: float = 0.1, progress_time: float = 10.0) -> None:
        import rclpy
        from rclpy import qos
        from rclpy.action import ActionServer, CancelResponse
        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        from vinum_bt.robot.ros2.adapter import RclpyFactory, _qos
        from vinum_bt.robot.ros2.workspace import activate

        activate()
        if rate_factor <= 0 or step <= 0:
            raise ValueError("rate_factor and step must be positive")
        self.robot, self.config, self.rate_factor, self.step = robot, config, rate_factor, step
        self.progress_radius, self.progress_time = progress_radius, progress_time
        self.make = RclpyFactory()
        self.goals: list[dict[str, Any]] = []
        self.frames_published = 0
        self.tree_status = ""
        self._calls: queue.SimpleQueue = queue.SimpleQueue()
        self._stop = threading.Event()
        self._mission_over = threading.Event()
        self._owns_rclpy = not rclpy.ok()
        if self._owns_rclpy:
            rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)  # vinum handles SIGINT/SIGTERM
        node = self.node = rclpy.create_node("vinum_sim")
        c, cls, depth = config, self.make.message_class, int(config["qos_depth"])
        cam_qos = _qos(qos, "reliable", depth)  # as the ZED and RealSense drivers publish; best-effort readers match too
        self._pub = {
            "clock": node.create_publisher(cls("rosgraph_msgs/msg/Clock"), "/clock", 10),
            "tf": node.create_publisher(cls("tf2_msgs/msg/TFMessage"), c["tf_topic"], qos.QoSProfile(depth=100, reliability=qos.ReliabilityPolicy.RELIABLE)),
            "tf_static": node.create_publisher(cls("tf2_msgs/msg/TFMessage"), c["tf_static_topic"], _qos(qos, "latched", depth)),
            "odom": node.create_publisher(cls("nav_msgs/msg/Odometry"), c["odom_topic"], _qos(qos, c["odom_qos"], depth)),
            "colour": node.create_publisher(cls("sensor_msgs/msg/Image"), c["camera.colour_topic"], cam_qos),
            "depth": node.create_publisher(cls("sensor_msgs/msg/Image"), c["camera.depth_topic"], cam_qos),
            "info": node.create_publisher(cls("sensor_msgs/msg/CameraInfo"), c["camera.info_topic"], cam_qos),
        }
        node.create_subscription(cls("std_msgs/msg/String"), c["tree_status_topic"], self._on_tree_status, _qos(qos, "latched", depth))
        group = ReentrantCallbackGroup()
        accept = lambda _request: CancelResponse.ACCEPT  # noqa: E731
        from nav2_msgs.action import NavigateToPose
        from vinum_interfaces.action import PruneVine

        self._servers = [
            ActionServer(node, NavigateToPose, c["navigation.action"], self._navigate, cancel_callback=accept, callback_group=group),
            ActionServer(node, PruneVine, c["prune.action"], self._prune, cancel_callback=accept, callback_group=group),
        ]
        self._executor = MultiThreadedExecutor(num_threads=6)
        self._executor.add_node(node)
        self._spin = threading.Thread(target=self._executor.spin, name="vinum-sim-ros2", daemon=True)
        self._spin.start()
        self._static_sent = False
        self._closed = False

    # ------------------------------------------------------------ the simulation thread

    def _call(self, fn: Callable[[], Any], timeout: float = 30.0) -> Any:
        """Run ``fn`` on the simulation thread and return its result."""
        done = threading.Event()
        box: dict[str, Any] = {}

        def job() -> None:
            try:
                box["value"] = fn()
            except Exception as exc:  # handed back to the caller's thread
                box["error"] = exc
            done.set()

        self._calls.put(job)
        end = time.monotonic() + timeout
        while not done.wait(0.1):
            if self._stop.is_set() or time.monotonic() > end:
                raise RuntimeError("the simulator has stopped")
        if "error" in box:
            raise box["error"]
        return box.get("value")

    def run(self, max_time: float | None = None) -> str:
        """Simulate until the mission ends, ``max_time`` simulated seconds pass, or :meth:`stop`; returns why."""
        robot, period = self.robot, self.step / self.rate_factor
        next_wall = time.monotonic()
        last_frame = None
        self._publish_state()
        while True:
            if self._stop.is_set():
                return "interrupted"
            if self._mission_over.is_set():
                return "mission ended"
            if max_time is not None and robot.clock.now() >= max_time:
                return "max time"
            while not self._calls.empty():
                self._calls.get_nowait()()
            robot.advance(self.step)
            self._publish_state()
            frame = robot.frame()
            if frame is not None and frame.stamp != last_frame:
                last_frame = frame.stamp
                self._publish_frame(frame)
            next_wall += period
            delay = next_wall - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            elif delay < -1.0:
                next_wall = time.monotonic()  # behind: run slower than asked, never in a burst

    def stop(self) -> None:
        """Make :meth:`run` return (safe from a signal handler)."""
        self._stop.set()

    def _publish_state(self) -> None:
        c, make, t = self.config, self.make, self.robot.clock.now()
        self._pub["clock"].publish(make("rosgraph_msgs/msg/Clock", clock=m.time_msg(make, t)))
        base = self.robot.base_pose()
        tf = m.transform_stamped_msg(make, pose_matrix(base), c["frames.odom"], c["frames.base"], t)
        self._pub["tf"].publish(make("tf2_msgs/msg/TFMessage", transforms=[tf]))
        self._pub["odom"].publish(m.odometry_msg(make, base, t, c["frames.odom"], c["frames.base"]))

    def _publish_frame(self, frame: Any) -> None:
        c, make, t = self.config, self.make, frame.stamp
        camera = c["frames.camera"]
        if not self._static_sent:
            T_base_camera = np.linalg.inv(pose_matrix(self.robot.base_pose())) @ frame.T_map_camera
            self._pub["tf_static"].publish(
                make(
                    "tf2_msgs/msg/TFMessage",
                    transforms=[
                        m.transform_stamped_msg(make, np.eye(4), c["frames.map"], c["frames.odom"], t),
                        m.transform_stamped_msg(make, T_base_camera, c["frames.base"], camera, t),
                    ],
                )
            )
            self._static_sent = True
        height, width = frame.shape
        self._pub["colour"].publish(m.rgb_to_image(make, frame.rgb, c["camera.colour_encoding"], t, camera))
        self._pub["depth"].publish(m.depth_to_image(make, frame.depth, c["camera.depth_encoding"], t, camera))
        self._pub["info"].publish(m.intrinsics_to_camera_info(make, frame.K, frame.distortion, width, height, t, camera))
        if self._pub["colour"].get_subscription_count():
            self.frames_published += 1  # published to someone: what a subscriber could have received

    # ------------------------------------------------------------ executor threads

    def _on_tree_status(self, msg: Any) -> None:
        try:
            status = json.loads(msg.data).get("status", "")
        except (ValueError, AttributeError):
            return
        self.tree_status = status
        if status in ("SUCCESS", "FAILURE"):
            self._mission_over.set()

    def _journal(self, kind: str, **fields: Any) -> dict[str, Any]:
        entry = {"kind": kind, "t_start": self.robot.clock.now(), "status": "active", **fields}
        self.goals.append(entry)
        return entry

    def _end(self, entry: dict[str, Any], status: str, code: int = 0, message: str = "") -> None:
        entry.update(status=status, code=code, message=message, t_end=self.robot.clock.now())

    def _navigate(self, handle: Any) -> Any:
        goal = m.pose_stamped_to_pose2d(handle.request.pose)
        entry = self._journal("navigate", goal=[goal.x, goal.y, goal.yaw])
        task = self._call(lambda: self.robot.navigate(goal))
        start = self.robot.clock.now()
        anchor, anchor_t = self.robot.base_pose(), start
        c = self.config
        while True:
            status = task.status()
            if handle.is_cancel_requested and not status.done:
                self._call(task.cancel)
                status = TaskStatus.CANCELLED
            if status.done or not handle.is_active:
                break
            if self._stop.is_set():
                return self._abort(handle, entry, 0, "the simulator has stopped")
            now, here = self.robot.clock.now(), self.robot.base_pose()
            if here.distance_to(anchor) > self.progress_radius or abs(math.remainder(here.yaw - anchor.yaw, math.tau)) > 0.2:
                anchor, anchor_t = here, now
            elif now - anchor_t > self.progress_time:
                self._call(task.cancel)
                return self._abort(handle, entry, FAILED_TO_MAKE_PROGRESS, f"no progress in {self.progress_time:g} s (FollowPath: FAILED_TO_MAKE_PROGRESS)")
            remaining = float(task.feedback().get("distance_remaining", here.distance_to(goal)))
            handle.publish_feedback(m.navigate_feedback_msg(self.make, here, c["frames.map"], now, remaining, elapsed=now - start))
            time.sleep(_POLL)
        result = task.result()
        if status is TaskStatus.SUCCEEDED:
            self._end(entry, "succeeded")
            handle.succeed()
            return m.navigate_result_msg(self.make)
        if status is TaskStatus.CANCELLED and handle.is_cancel_requested:
            self._end(entry, "cancelled")
            handle.canceled()
            return m.navigate_result_msg(self.make)
        if status is TaskStatus.CANCELLED:  # pre-empted by a newer goal: Nav2 aborts it with an empty result
            return self._abort(handle, entry, 0, "")
        message = str(result.get("message", "aborted"))
        code = NO_VALID_PATH if "aborted" in message else FAILED_TO_MAKE_PROGRESS
        return self._abort(handle, entry, code, message)

    def _abort(self, handle: Any, entry: dict[str, Any], code: int, message: str) -> Any:
        self._end(entry, "aborted", code, message)
        if handle.is_active:
            handle.abort()
        return m.navigate_result_msg(self.make, code, message)

    def _prune(self, handle: Any) -> Any:
        vine: PruneRequest = m.prune_goal_request(handle.request)
        entry = self._journal("prune", vine_id=vine.vine_id, trunk=[vine.x, vine.y, vine.z])
        task = self._call(lambda: self.robot.prune(vine))
        while True:
            status = task.status()
            if handle.is_cancel_requested and not status.done:
                self._call(task.cancel)
                self._end(entry, "cancelled", _ARM_CANCELLED, "cancelled")
                handle.canceled()
                return m.prune_result_msg(self.make, False, _ARM_CANCELLED, "cancelled")
            if status.done:
                break
            if self._stop.is_set():
                self._end(entry, "aborted", _ARM_FAULT, "the simulator has stopped")
                handle.abort()
                return m.prune_result_msg(self.make, False, _ARM_FAULT, "the simulator has stopped")
            handle.publish_feedback(m.prune_feedback_msg(self.make, "cutting", 0))
            time.sleep(_POLL)
        message = str(task.result().get("message", ""))
        if status is TaskStatus.SUCCEEDED:
            self._end(entry, "succeeded", 0, message)
            handle.succeed()
            return m.prune_result_msg(self.make, True, 0, message)
        self._end(entry, "aborted", _ARM_FAULT, message)
        handle.abort()
        return m.prune_result_msg(self.make, False, _ARM_FAULT, message)

    def close(self) -> None:
        """Stop the executor, then destroy the node (and shut rclpy down when this started it); idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        while not self._calls.empty():
            self._calls.get_nowait()()
        self._executor.shutdown(timeout_sec=5.0)
        self._spin.join(timeout=5.0)
        for server in self._servers:
            server.destroy()
        self.node.destroy_node()
        if self._owns_rclpy:
            import rclpy

            rclpy.try_shutdown()
