"""The rclpy adapter against in-process NavigateToPose and PruneVine action servers over DDS.

Needs rclpy (``pip install ".[ros]"``) and the interfaces (``vinum ros2 build-interfaces``,
or a sourced ROS 2 Jazzy workspace); skipped only where rclpy is not installed.
"""

from __future__ import annotations

import time

import pytest
from ros2_helpers import ros_or_skip  # noqa: E402  (first: the private DDS domain)

rclpy = ros_or_skip()

from rclpy.action import ActionServer, CancelResponse  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402

from vinum_bt.robot.interface import PruneRequest  # noqa: E402
from vinum_bt.robot.profile import RobotProfile  # noqa: E402
from vinum_bt.robot.ros2 import mapping as m  # noqa: E402
from vinum_bt.robot.ros2.adapter import RclpyFactory, make_ros2_robot  # noqa: E402
from vinum_bt.tasks import TaskStatus  # noqa: E402
from vinum_bt.types import Pose2D  # noqa: E402


def _wait(predicate, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return False


@pytest.fixture()
def servers():
    from nav2_msgs.action import NavigateToPose

    make = RclpyFactory()
    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node("mock_servers")
    received = {}

    def navigate(handle):
        received["nav"] = m.pose_stamped_to_pose2d(handle.request.pose)
        handle.publish_feedback(m.navigate_feedback_msg(make, Pose2D(0, 0), "map", 0.0, 1.5))
        for _ in range(100):
            if handle.is_cancel_requested:
                handle.canceled()
                return m.navigate_result_msg(make)
            if received["nav"].x > 100:
                break
            time.sleep(0.01)
        if received["nav"].x > 100:
            handle.abort()
            return m.navigate_result_msg(make, 105, "no progress")  # FollowPath FAILED_TO_MAKE_PROGRESS
        handle.succeed()
        return m.navigate_result_msg(make)

    servers = [ActionServer(node, NavigateToPose, "navigate_to_pose", navigate, cancel_callback=lambda _: CancelResponse.ACCEPT)]
    from vinum_interfaces.action import PruneVine

    def prune(handle):
        received["prune"] = m.prune_goal_request(handle.request)
        handle.publish_feedback(m.prune_feedback_msg(make, "cutting", 1))
        handle.succeed()
        return m.prune_result_msg(make, True, 0, "1 cut")

    servers.append(ActionServer(node, PruneVine, "prune_vine", prune))
    executor = MultiThreadedExecutor()
    executor.add_node(node)
    import threading

    threading.Thread(target=executor.spin, daemon=True).start()
    yield received
    executor.shutdown()
    node.destroy_node()


def test_navigate_feedback_result_and_codes(servers):
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    try:
        task = robot.navigate(Pose2D(2.0, 1.0, 0.5))
        assert _wait(lambda: task.status().done)
        assert task.status() is TaskStatus.SUCCEEDED
        assert servers["nav"].x == pytest.approx(2.0)
        failing = robot.navigate(Pose2D(200.0, 0.0))
        assert _wait(lambda: failing.status().done)
        assert failing.status() is TaskStatus.FAILED and failing.result()["code"] == 105
    finally:
        robot.close()


def test_halt_cancels_the_goal(servers):
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    try:
        task = robot.navigate(Pose2D(2.0, 1.0, 0.0))
        assert _wait(lambda: task.status() is TaskStatus.ACTIVE)
        robot.halt()
        assert _wait(lambda: task.status().done)
        assert task.status() is TaskStatus.CANCELLED
    finally:
        robot.close()


def test_prune_vine_action(servers):
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    try:
        task = robot.prune(PruneRequest(4, 1.0, 2.0, 0.3))
        assert _wait(lambda: task.status().done)
        assert task.status() is TaskStatus.SUCCEEDED and task.result()["message"] == "1 cut"
        assert servers["prune"] == PruneRequest(4, 1.0, 2.0, 0.3)
    finally:
        robot.close()


def test_close_cancels_the_active_goal_and_is_idempotent(servers):
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    task = robot.navigate(Pose2D(2.0, 1.0, 0.0))
    assert _wait(lambda: task.status() is TaskStatus.ACTIVE)
    with robot:
        pass  # leaving the block closes the robot
    assert task.status() is TaskStatus.CANCELLED  # the server confirmed before the node went away
    assert not robot._spin.is_alive()
    robot.close()


def test_a_frame_newer_than_tf_waits_for_it():
    """A synced frame stamped after the newest tf is placed once tf catches up, not dropped."""
    import numpy as np

    from vinum_bt.robot.ros2.config import load_ros2_config
    from vinum_bt.robot.ros2.simbag import pose_matrix

    config = load_ros2_config("hyqreal")
    make = RclpyFactory()
    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node("fake_camera")
    cls = make.message_class
    from rclpy import qos

    tf_pub = node.create_publisher(cls("tf2_msgs/msg/TFMessage"), "tf", qos.QoSProfile(depth=100, reliability=qos.ReliabilityPolicy.RELIABLE))
    static = node.create_publisher(
        cls("tf2_msgs/msg/TFMessage"), "tf_static", qos.QoSProfile(depth=1, durability=qos.DurabilityPolicy.TRANSIENT_LOCAL, reliability=qos.ReliabilityPolicy.RELIABLE)
    )
    images = {
        k: node.create_publisher(cls(t), config[f"camera.{k}_topic"], qos.QoSProfile(depth=5, reliability=qos.ReliabilityPolicy.RELIABLE))
        for k, t in (("colour", "sensor_msgs/msg/Image"), ("depth", "sensor_msgs/msg/Image"), ("info", "sensor_msgs/msg/CameraInfo"))
    }
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    try:
        camera, now = config["frames.camera"], robot.clock.now()
        static.publish(
            make(
                "tf2_msgs/msg/TFMessage",
                transforms=[m.transform_stamped_msg(make, np.eye(4), "map", "odom", now), m.transform_stamped_msg(make, np.eye(4), "base_link", camera, now)],
            )
        )
        tf_pub.publish(make("tf2_msgs/msg/TFMessage", transforms=[m.transform_stamped_msg(make, np.eye(4), "odom", "base_link", now - 1.0)]))
        stamp = now  # one second after the newest tf: beyond the lookup tolerance
        rgb, depth = np.zeros((4, 6, 3), np.uint8), np.ones((4, 6), np.float32)
        assert _wait(lambda: all(p.get_subscription_count() for p in images.values()))
        images["colour"].publish(m.rgb_to_image(make, rgb, config["camera.colour_encoding"], stamp, camera))
        images["depth"].publish(m.depth_to_image(make, depth, config["camera.depth_encoding"], stamp, camera))
        images["info"].publish(m.intrinsics_to_camera_info(make, np.eye(3), np.zeros(5), 6, 4, stamp, camera))
        time.sleep(0.2)
        assert robot.frame() is None and robot.dropped_frames == 0  # parked, waiting for tf
        tf_pub.publish(make("tf2_msgs/msg/TFMessage", transforms=[m.transform_stamped_msg(make, pose_matrix(Pose2D(1.0, 2.0, 0.0)), "odom", "base_link", stamp)]))
        assert _wait(lambda: robot.frame() is not None, 5.0)
        assert robot.frame().T_map_camera[:2, 3] == pytest.approx([1.0, 2.0])
        assert robot.dropped_frames == 0
    finally:
        robot.close()
        node.destroy_node()


def test_estop_and_pause_topics_reach_the_runs_operator():
    """The e-stop and pause topics only drive the Operator (the run's hold gate acts on it)."""
    from rclpy import qos
    from std_msgs.msg import Bool

    from vinum_bt.runner.events import EventStream
    from vinum_bt.runner.operator import Operator

    if not rclpy.ok():
        rclpy.init()
    node = rclpy.create_node("operator_panel")
    reliable = qos.QoSProfile(depth=10, reliability=qos.ReliabilityPolicy.RELIABLE)
    estop, pause = node.create_publisher(Bool, "estop", reliable), node.create_publisher(Bool, "pause", reliable)
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    operator = Operator()
    try:
        robot.attach(operator, EventStream())
        assert _wait(lambda: estop.get_subscription_count() and pause.get_subscription_count())
        estop.publish(Bool(data=True))
        assert _wait(lambda: operator.estopped)
        estop.publish(Bool(data=False))
        assert _wait(lambda: not operator.estopped)
        pause.publish(Bool(data=True))
        assert _wait(lambda: operator.paused)
        pause.publish(Bool(data=False))
        assert _wait(lambda: not operator.paused)
    finally:
        robot.close()
        node.destroy_node()


@pytest.mark.parametrize(
    "override, needle",
    [
        ("camera.sync_slop:=-1.0", "--ros-args -p: error: camera.sync_slop must be positive, got -1.0"),
        ("camera.sync_slop:=abc", "--ros-args -p: error: Trying to set parameter 'camera.sync_slop' to 'abc' of type 'STRING', expecting type 'DOUBLE'"),
    ],
)
def test_a_bad_parameter_override_is_one_line_and_exit_2(override: str, needle: str, tmp_path) -> None:
    import subprocess
    import sys

    argv = [sys.executable, "-m", "vinum_bt", "run", "--robot", "ros2", "--profile", "hyqreal", "--view", "none", "--out", str(tmp_path / "run"), "--ros-args", "-p", override]
    done = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert any(line.startswith(needle) for line in lines), done.stderr
    assert "Traceback" not in done.stderr
