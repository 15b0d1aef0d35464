"""The rclpy adapter against mock Nav2 and PruneVine action servers (needs ROS 2 Jazzy).

Run on a ROS 2 machine, after building the workspace (docs/ros2.md):

    source /opt/ros/jazzy/setup.bash && source install/setup.bash
    python -m pytest tests/test_ros2_adapter.py
"""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.action import ActionServer, CancelResponse  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402

from vinum_bt.robot.interface import PruneRequest, TaskStatus  # noqa: E402
from vinum_bt.robot.profile import RobotProfile  # noqa: E402
from vinum_bt.robot.ros2 import mapping as m  # noqa: E402
from vinum_bt.robot.ros2.adapter import RclpyFactory, make_ros2_robot  # noqa: E402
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
            return m.navigate_result_msg(make, 9003, "timeout")
        handle.succeed()
        return m.navigate_result_msg(make)

    servers = [ActionServer(node, NavigateToPose, "navigate_to_pose", navigate, cancel_callback=lambda _: CancelResponse.ACCEPT)]
    try:
        from vinum_interfaces.action import PruneVine

        def prune(handle):
            received["prune"] = m.prune_goal_request(handle.request)
            handle.publish_feedback(m.prune_feedback_msg(make, "cutting", 1))
            handle.succeed()
            return m.prune_result_msg(make, True, 0, "1 cut")

        servers.append(ActionServer(node, PruneVine, "prune_vine", prune))
    except ImportError:
        pass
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
        assert failing.status() is TaskStatus.FAILED and failing.result()["code"] == 9003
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
    pytest.importorskip("vinum_interfaces")
    robot = make_ros2_robot(RobotProfile("hyqreal", 1.0, (0.0, 0.3)))
    try:
        task = robot.prune(PruneRequest(4, 1.0, 2.0, 0.3))
        assert _wait(lambda: task.status().done)
        assert task.status() is TaskStatus.SUCCEEDED and task.result()["message"] == "1 cut"
        assert servers["prune"] == PruneRequest(4, 1.0, 2.0, 0.3)
    finally:
        robot.close()
