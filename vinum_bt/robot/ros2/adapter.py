"""The robot port over ROS 2 Jazzy (rclpy): how a mission runs on HyQReal or the Aliengo.

This module is the only place vinum_bt imports rclpy, and only inside
:func:`make_ros2_robot`, so the rest of the program (and every test without ROS)
never needs it. It is deliberately thin: every conversion is a pure function of
:mod:`vinum_bt.robot.ros2.mapping`, tf chains are :class:`~vinum_bt.robot.ros2.tf.TransformTree`,
frame pairing is :class:`~vinum_bt.robot.ros2.sync.ApproximateSync`; this file
only wires them to subscriptions, action clients, a service and publishers.

:class:`Ros2Robot` is *composed with* an rclpy ``Node`` (it holds one; it does not
subclass it). Every name is relative (``--ros-args -r __ns:=/hyqreal`` gives one
executive per robot) and every name and QoS is a node parameter, declared from the
robot's ``config/ros2/<robot>.yaml`` (see :mod:`vinum_bt.robot.ros2.config`):

* camera: colour + aligned depth + camera_info with the QoS ``camera.qos``, approximate-time
  synced; the frame's ``T_map_camera`` is tf (``tf`` + ``tf_static``) at the image stamp.
  A frame newer than the newest tf waits for it (at most ``TF_WAIT`` seconds of ROS
  time, then it is dropped and counted in ``dropped_frames``);
* ``base_pose``: tf ``map -> base_link`` (newest), else the newest odometry;
* ``navigate``: the Nav2 ``NavigateToPose`` action (feedback, result error codes,
  cancel on halt or pre-emption), or with ``navigation.goal_topic`` set a plain
  PoseStamped goal topic, arrived once the base is within ``navigation.arrive_tolerance``;
* ``prune``: the ``vinum_interfaces/action/PruneVine`` action;
* operator (after :meth:`Ros2Robot.attach`): a ``std_srvs/SetBool`` pause service and a
  ``std_msgs/Bool`` pause topic, an advisory ``std_msgs/Bool`` e-stop topic; they only
  call the run's Operator (``pause``/``resume``/``estop``), exactly as the dashboard does,
  and the run's hold gate cancels and holds; and the tree status after every tick as JSON on a latched
  ``std_msgs/String`` topic (not py_trees_ros' BehaviourTree message: its tree-watcher
  needs py_trees_ros' snapshot-stream services too, which we do not reimplement).

rclpy callbacks run on a background executor thread; the tick thread only reads
state under a lock, so no tick ever waits on ROS. :meth:`Ros2Robot.close` (also the end
of ``with robot:``) cancels the active goals, waits briefly for the servers to confirm,
stops the executor thread and only then destroys the node.

The interface packages outside the PyPI wheels (nav2_msgs, tf2_msgs, vinum_interfaces)
come from a sourced ROS 2 workspace or from ``vinum ros2 build-interfaces``
(:mod:`vinum_bt.robot.ros2.workspace`).
"""

from __future__ import annotations

import array
import importlib
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from vinum_bt.errors import Position, VinumError
from vinum_bt.events import Event, TickEvent, TreeEvent
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import ClosesOnExit, PruneRequest
from vinum_bt.robot.profile import RobotProfile, load_profile
from vinum_bt.robot.ros2 import mapping as m
from vinum_bt.robot.ros2.config import SCHEMA, Ros2Config, check_params, load_ros2_config
from vinum_bt.robot.ros2.sync import ApproximateSync
from vinum_bt.robot.ros2.tf import TransformTree
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D

__all__ = ["RclpyFactory", "RosClock", "Ros2Robot", "make_ros2_robot"]

TF_WAIT = 2.0
"""ROS seconds a synced frame may wait for tf at its stamp before it is dropped."""
CLOSE_WAIT = 3.0
"""Wall seconds :meth:`Ros2Robot.close` waits for the servers to confirm the cancels."""

_TYPECODES = {
    "boolean": "B",
    "octet": "B",
    "uint8": "B",
    "int8": "b",
    "uint16": "H",
    "int16": "h",
    "uint32": "I",
    "int32": "i",
    "uint64": "Q",
    "int64": "q",
    "float": "f",
    "double": "d",
}


class RclpyFactory:
    """``make(typename, **fields)`` for rclpy: the twin of :class:`~vinum_bt.robot.ros2.types.TypestoreFactory`.

    ``pkg/msg/Name`` is ``pkg.msg.Name``, ``pkg/action/A_Goal`` is ``pkg.action.A.Goal``,
    ``pkg/srv/S_Request`` is ``pkg.srv.S.Request``. numpy arrays become what rclpy's
    field setters accept (``array.array`` for sequences, numpy for fixed arrays).
    """

    def __init__(self) -> None:
        self._classes: dict[str, Any] = {}

    def message_class(self, typename: str) -> Any:
        """The rclpy class of ``typename``."""
        cls = self._classes.get(typename)
        if cls is None:
            pkg, kind, name = typename.split("/")
            module = importlib.import_module(f"{pkg}.{kind}")
            if kind == "msg":
                cls = getattr(module, name)
            else:
                base, _, part = name.partition("_")
                cls = getattr(getattr(module, base), part)
            self._classes[typename] = cls
        return cls

    def __call__(self, typename: str, **fields: Any) -> Any:
        cls = self.message_class(typename)
        types = cls.get_fields_and_field_types()
        for name, value in fields.items():
            if isinstance(value, np.ndarray):
                kind = types[name]
                if kind.startswith("sequence<"):
                    elem = kind[len("sequence<") :].split(",")[0].rstrip(">")
                    fields[name] = array.array(_TYPECODES[elem], value.astype(np.dtype(_TYPECODES[elem])).tobytes())
                else:
                    fields[name] = value
        return cls(**fields)


class RosClock:
    """ROS time from the node's clock (simulated time when ``use_sim_time`` is set)."""

    def __init__(self, node: Any) -> None:
        self._node = node

    def now(self) -> float:
        return self._node.get_clock().now().nanoseconds * 1e-9


def _qos(rclpy_qos: Any, name: str, depth: int) -> Any:
    if name == "sensor_data":
        return rclpy_qos.qos_profile_sensor_data
    durability = rclpy_qos.DurabilityPolicy.TRANSIENT_LOCAL if name == "latched" else rclpy_qos.DurabilityPolicy.VOLATILE
    return rclpy_qos.QoSProfile(
        depth=1 if name == "latched" else depth, reliability=rclpy_qos.ReliabilityPolicy.RELIABLE, durability=durability, history=rclpy_qos.HistoryPolicy.KEEP_LAST
    )


class _ActionTask:
    """Drives a :class:`ManualTask` from one rclpy action goal's futures and callbacks."""

    def __init__(self, client: Any, goal: Any, feedback: Any, result: Any, lock: threading.Lock) -> None:
        self.task = ManualTask(on_cancel=self._cancel)
        self._lock = lock
        self._feedback = feedback
        self._result = result
        self._handle: Any = None
        future = client.send_goal_async(goal, feedback_callback=self._on_feedback)
        future.add_done_callback(self._on_goal_response)

    def _on_feedback(self, message: Any) -> None:
        with self._lock:
            self.task.set_active(**self._feedback(message.feedback))

    def _on_goal_response(self, future: Any) -> None:
        handle = future.result()
        with self._lock:
            if handle is None or not handle.accepted:
                self.task.finish(TaskStatus.FAILED, 1, "goal rejected by the action server")
                return
            self._handle = handle
            self.task.set_active()
            cancel_now = self.task.cancel_requested
        handle.get_result_async().add_done_callback(self._on_result)
        if cancel_now:
            handle.cancel_goal_async()

    def _on_result(self, future: Any) -> None:
        response = future.result()
        status, info = self._result(response.result, response.status)
        with self._lock:
            self.task.finish(status, **info)

    def _cancel(self, task: ManualTask) -> None:
        # the server confirms with a CANCELED result, which finishes the task; before the
        # goal is accepted, _on_goal_response sees cancel_requested and cancels it then
        if self._handle is not None:
            self._handle.cancel_goal_async()


class Ros2Robot(ClosesOnExit):
    """The robot port over an rclpy node (built by :func:`make_ros2_robot`)."""

    def __init__(self, node: Any, profile: RobotProfile, config: Ros2Config) -> None:
        from rclpy import qos as rclpy_qos
        from rclpy.action import ActionClient
        from rclpy.callback_groups import MutuallyExclusiveCallbackGroup

        self.node = node
        self.profile = profile
        self.config = config
        self.clock = RosClock(node)
        self.make = RclpyFactory()
        self._lock = threading.Lock()
        p = self._declare_parameters(node, config)
        self.params = p
        depth = int(p["qos_depth"])
        self._tf = TransformTree()
        self._sync = ApproximateSync(("colour", "depth", "info"), float(p["camera.sync_slop"]))
        self._frame: RGBDFrame | None = None
        self._waiting: list[dict[str, Any]] = []  # synced frames waiting for tf at their stamp
        self._odom: Pose2D | None = None
        self._nav_tasks: list[ManualTask] = []
        self._prune_tasks: list[ManualTask] = []
        self._topic_goal: tuple[ManualTask, Pose2D] | None = None
        self.dropped_frames = 0  # synced frames dropped for want of tf at their stamp
        self.frames_received = 0  # synced frames placed in map
        cam_qos = _qos(rclpy_qos, p["camera.qos"], depth)
        # images take long to convert: tf, odometry and /clock (the node's default group) run beside them
        camera, poses = MutuallyExclusiveCallbackGroup(), MutuallyExclusiveCallbackGroup()
        cls = self.make.message_class
        node.create_subscription(cls("sensor_msgs/msg/Image"), p["camera.colour_topic"], lambda msg: self._on_camera("colour", msg), cam_qos, callback_group=camera)
        node.create_subscription(cls("sensor_msgs/msg/Image"), p["camera.depth_topic"], lambda msg: self._on_camera("depth", msg), cam_qos, callback_group=camera)
        node.create_subscription(cls("sensor_msgs/msg/CameraInfo"), p["camera.info_topic"], lambda msg: self._on_camera("info", msg), cam_qos, callback_group=camera)
        tf_qos = rclpy_qos.QoSProfile(depth=100, reliability=rclpy_qos.ReliabilityPolicy.RELIABLE)
        node.create_subscription(cls("tf2_msgs/msg/TFMessage"), p["tf_topic"], lambda msg: self._on_tf(msg, False), tf_qos, callback_group=poses)
        node.create_subscription(cls("tf2_msgs/msg/TFMessage"), p["tf_static_topic"], lambda msg: self._on_tf(msg, True), _qos(rclpy_qos, "latched", depth), callback_group=poses)
        node.create_subscription(cls("nav_msgs/msg/Odometry"), p["odom_topic"], self._on_odom, _qos(rclpy_qos, p["odom_qos"], depth), callback_group=poses)
        self._nav_client = None
        self._goal_pub = None
        if p["navigation.goal_topic"]:
            self._goal_pub = node.create_publisher(cls("geometry_msgs/msg/PoseStamped"), p["navigation.goal_topic"], _qos(rclpy_qos, "reliable", depth))
            node.create_timer(0.1, self._check_topic_goal)
        else:
            self._nav_client = ActionClient(node, importlib.import_module("nav2_msgs.action").NavigateToPose, p["navigation.action"])
        try:
            prune_action = importlib.import_module("vinum_interfaces.action").PruneVine
        except ImportError:
            prune_action = None
        self._prune_client = ActionClient(node, prune_action, p["prune.action"]) if prune_action is not None else None
        self._status_pub = node.create_publisher(cls("std_msgs/msg/String"), p["tree_status_topic"], _qos(rclpy_qos, "latched", depth))
        self._tree: TreeEvent | None = None
        self._operator: Any = None
        self._executor: Any = None
        self._spin: threading.Thread | None = None
        self._owns_rclpy = False
        self._closed = False

    @staticmethod
    def _declare_parameters(node: Any, config: Ros2Config) -> dict[str, Any]:
        """The file's values as node parameters; ``--ros-args -p`` overrides are checked as the file is.

        An override of another type than the file's (``camera.sync_slop:=abc``) is refused by
        rclpy itself; it is reported the same way, at the command line.
        """
        from rclpy.exceptions import ParameterException

        try:
            values = {name: node.declare_parameter(name, config[name]).value for name in SCHEMA}
        except ParameterException as exc:
            raise VinumError(f"{exc}", where=Position("--ros-args -p"), hint="give the value in the type the parameters file uses (docs/ros2.md)") from None
        return check_params(values, Position("--ros-args -p"))

    # ------------------------------------------------------------ callbacks (executor thread)

    def _on_tf(self, msg: Any, static: bool) -> None:
        with self._lock:
            for tf in msg.transforms:
                self._tf.add(tf.header.frame_id, tf.child_frame_id, m.transform_to_matrix(tf.transform), m.stamp_to_seconds(tf.header.stamp), static)
            waiting, self._waiting = self._waiting, []
        for matched in waiting:
            self._place(matched)

    def _on_odom(self, msg: Any) -> None:
        with self._lock:
            self._odom = m.odometry_to_pose2d(msg)

    def _on_camera(self, kind: str, msg: Any) -> None:
        with self._lock:
            matched = self._sync.add(kind, m.stamp_to_seconds(msg.header.stamp), msg)
        if matched is not None:
            self._place(matched)

    def _place(self, matched: dict[str, Any]) -> None:
        """Make a synced frame the newest, placed by tf at its stamp; park it while tf lags behind."""
        colour = matched["colour"]
        stamp = m.stamp_to_seconds(colour.header.stamp)
        with self._lock:
            try:
                T = self._tf.lookup(self.params["frames.map"], colour.header.frame_id, stamp)
            except LookupError as exc:
                if self.clock.now() - stamp < TF_WAIT:
                    self._waiting = [w for w in self._waiting if self.clock.now() - m.stamp_to_seconds(w["colour"].header.stamp) < TF_WAIT][-4:]
                    self._waiting.append(matched)
                    return
                self.dropped_frames += 1
                self.node.get_logger().warning(f"dropping frame: {exc}", throttle_duration_sec=5.0)
                return
        try:
            frame = m.rgbd_frame(colour, matched["depth"], matched["info"], T)
        except VinumError as exc:
            self.node.get_logger().error(str(exc), throttle_duration_sec=5.0)
            return
        with self._lock:
            self.frames_received += 1
            if self._frame is None or frame.stamp > self._frame.stamp:
                self._frame = frame

    def _check_topic_goal(self) -> None:
        with self._lock:
            if self._topic_goal is None:
                return
            task, goal = self._topic_goal
            here = self._pose_locked()
            if task.status().done or here is None:
                return
            distance = here.distance_to(goal)
            task.set_active(distance_remaining=distance, pose=here)
            if distance <= float(self.params["navigation.arrive_tolerance"]):
                task.finish(TaskStatus.SUCCEEDED, 0, "within arrive_tolerance of the goal")
                self._topic_goal = None

    # ------------------------------------------------------------ robot port (tick thread)

    def frame(self) -> RGBDFrame | None:
        with self._lock:
            return self._frame

    def _pose_locked(self) -> Pose2D | None:
        try:
            T = self._tf.lookup(self.params["frames.map"], self.params["frames.base"], None)
        except LookupError:
            return self._odom
        return Pose2D(float(T[0, 3]), float(T[1, 3]), float(np.arctan2(T[1, 0], T[0, 0])))

    def base_pose(self) -> Pose2D:
        with self._lock:
            pose = self._pose_locked()
        return pose if pose is not None else Pose2D(0.0, 0.0, 0.0)

    def _start_action(self, client: Any, name: str, goal: Any, feedback: Any, result: Any) -> ManualTask:
        if client is None or not client.server_is_ready():
            task = ManualTask()
            task.finish(TaskStatus.FAILED, 2, f"action server '{name}' is not available")
            return task
        with self._lock:
            task = _ActionTask(client, goal, feedback, result, self._lock).task
        return task

    def navigate(self, goal: Pose2D) -> ManualTask:
        for task in self._nav_tasks:
            task.cancel()  # a new goal pre-empts the previous one
        now, frame = self.clock.now(), self.params["frames.map"]
        if self._goal_pub is not None:
            task = ManualTask()
            self._goal_pub.publish(m.pose2d_to_pose_stamped(self.make, goal, frame, now))
            with self._lock:
                task.set_active(distance_remaining=float("nan"))
                self._topic_goal = (task, goal)
        else:
            msg = m.navigate_goal(self.make, goal, frame, now, self.params["navigation.behavior_tree"])
            task = self._start_action(self._nav_client, self.params["navigation.action"], msg, m.navigate_feedback, m.navigate_result)
        self._nav_tasks = [t for t in self._nav_tasks if not t.status().done] + [task]
        return task

    def prune(self, vine: PruneRequest) -> ManualTask:
        if self._prune_client is None:
            task = ManualTask()
            task.finish(TaskStatus.FAILED, 2, "the vinum_interfaces package (PruneVine action) is not built in this workspace")
            return task
        msg = m.prune_goal(self.make, vine, self.params["frames.map"], self.clock.now())
        task = self._start_action(self._prune_client, self.params["prune.action"], msg, m.prune_feedback, m.prune_result)
        self._prune_tasks = [t for t in self._prune_tasks if not t.status().done] + [task]
        return task

    def halt(self) -> None:
        for task in self._nav_tasks + self._prune_tasks:
            task.cancel()
        self._nav_tasks, self._prune_tasks = [], []
        with self._lock:
            self._topic_goal = None

    # ------------------------------------------------------------ operator and tree status

    def attach(self, operator: Any, events: Any) -> None:
        """Connect the operator's ROS 2 controls to ``operator`` and publish the tree from ``events``.

        ``operator`` is the run's :class:`vinum_bt.mission.operator.Operator` (or None for no
        controls); ``events`` the run's event stream.
        """
        from rclpy import qos as rclpy_qos

        p, cls, depth = self.params, self.make.message_class, int(self.params["qos_depth"])
        if operator is not None:
            self._operator = operator
            set_bool = importlib.import_module("std_srvs.srv").SetBool
            self.node.create_service(set_bool, p["operator.pause_service"], self._on_pause_service)
            reliable = _qos(rclpy_qos, "reliable", depth)
            self.node.create_subscription(cls("std_msgs/msg/Bool"), p["operator.pause_topic"], lambda msg: self._set_paused(bool(msg.data)), reliable)
            self.node.create_subscription(cls("std_msgs/msg/Bool"), p["operator.estop_topic"], self._on_estop, reliable)
        events.subscribe(self._on_event)

    def _set_paused(self, paused: bool) -> None:
        (self._operator.pause if paused else self._operator.resume)(who="ros2")

    def _on_pause_service(self, request: Any, response: Any) -> Any:
        self._set_paused(bool(request.data))
        response.success = True
        response.message = "paused" if request.data else "resumed"
        return response

    def _on_estop(self, msg: Any) -> None:
        if msg.data:
            self._operator.estop(who="ros2")
        else:
            self._operator.clear_estop(who="ros2")

    def _on_event(self, event: Event) -> None:
        if isinstance(event, TreeEvent):
            self._tree = event
        elif isinstance(event, TickEvent):
            self._status_pub.publish(m.string_msg(self.make, m.tree_snapshot(self._tree, event)))

    def close(self) -> None:
        """Cancel the active goals, let the last tree status be delivered, stop the executor thread, destroy the node; idempotent."""
        if self._closed:
            return
        self._closed = True
        tasks = self._nav_tasks + self._prune_tasks
        self.halt()
        end = time.monotonic() + CLOSE_WAIT
        while self._spin is not None and time.monotonic() < end and not all(t.status().done for t in tasks):
            time.sleep(0.02)  # the servers confirm the cancels on the executor thread
        from rclpy.duration import Duration

        self._status_pub.wait_for_all_acked(Duration(seconds=1.0))  # the final tree status reaches its readers
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=CLOSE_WAIT)
        if self._spin is not None:
            self._spin.join(timeout=CLOSE_WAIT)
        self.node.destroy_node()
        if self._owns_rclpy:
            import rclpy

            rclpy.try_shutdown()


def make_ros2_robot(profile: RobotProfile | str | Path, params_file: str | Path | None = None, *, node_name: str = "vinum") -> Ros2Robot:
    """Start rclpy, create the ``vinum`` node and spin it on a background thread.

    ``params_file`` is the ROS 2 interface file (default ``config/ros2/<profile.name>.yaml``);
    ``--ros-args`` on the process command line (namespace, remaps, ``-p`` overrides) apply
    as usual. Waits up to ``navigation.server_timeout`` seconds for Nav2's action server
    and ``prune.server_timeout`` for the arm's, here at start-up, never during a tick.
    """
    try:
        import rclpy
        from rclpy.executors import MultiThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
    except ImportError:
        raise VinumError("rclpy is not available", hint='pip install ".[ros]" or source /opt/ros/jazzy/setup.bash first') from None
    import sys

    from vinum_bt.robot.ros2.workspace import activate

    activate()
    if not isinstance(profile, RobotProfile):
        profile = load_profile(profile)
    config = load_ros2_config(params_file if params_file is not None else profile.name)
    owns = not rclpy.ok()
    if owns:
        rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)  # vinum handles SIGINT/SIGTERM
    node = rclpy.create_node(node_name)
    try:
        robot = Ros2Robot(node, profile, config)
    except VinumError:  # a bad -p override
        node.destroy_node()
        if owns:
            rclpy.try_shutdown()
        raise
    robot._owns_rclpy = owns
    robot._executor = MultiThreadedExecutor(num_threads=4)
    robot._executor.add_node(node)
    robot._spin = threading.Thread(target=robot._executor.spin, name="vinum-ros2", daemon=True)
    robot._spin.start()
    if not node.get_parameter("use_sim_time").value and node.count_publishers("/clock"):
        node.get_logger().warning("something publishes /clock (a simulator?) but use_sim_time is off: frames will look stale; run with --ros-args -p use_sim_time:=true")
    if node.get_parameter("use_sim_time").value:
        end = time.monotonic() + float(robot.params["navigation.server_timeout"])
        while robot.clock.now() == 0.0 and time.monotonic() < end:
            time.sleep(0.05)  # the mission clock starts at the first /clock, not at 0
        if robot.clock.now() == 0.0:
            robot.close()
            raise VinumError("use_sim_time is set but nothing publishes /clock", hint="start the simulator first: vinum sim serve --ros2")
    if robot._nav_client is not None and not robot._nav_client.wait_for_server(timeout_sec=float(robot.params["navigation.server_timeout"])):
        node.get_logger().warning(f"no NavigateToPose server on '{robot.params['navigation.action']}' yet; goals fail until it appears")
    if robot._prune_client is not None and not robot._prune_client.wait_for_server(timeout_sec=float(robot.params["prune.server_timeout"])):
        node.get_logger().warning(f"no PruneVine server on '{robot.params['prune.action']}' yet; pruning fails until it appears")
    return robot
