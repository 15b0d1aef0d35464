"""Every message the ROS 2 adapter sends or receives, built with the Jazzy typestore,
round-tripped through CDR and mapped back to the mission's values."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinum_bt.errors import VinumError
from vinum_bt.events import NodeInfo, NodeStatus, TickEvent, TreeEvent
from vinum_bt.robot.interface import PruneRequest
from vinum_bt.robot.ros2 import mapping as m
from vinum_bt.robot.ros2.types import NAVIGATE_TO_POSE, PRUNE_VINE, SET_BOOL, TypestoreFactory
from vinum_bt.tasks import TaskStatus
from vinum_bt.types import Pose2D, RowLine, TrunkDetection, VineTrack

MAKE = TypestoreFactory()


def cdr(message, typename):
    """The message after a trip through CDR bytes, as a bag or the wire would give it back."""
    return MAKE.deserialize(MAKE.serialize(message, typename), typename)


def _pose_close(a: Pose2D, b: Pose2D) -> None:
    assert a.x == pytest.approx(b.x, abs=1e-9)
    assert a.y == pytest.approx(b.y, abs=1e-9)
    assert math.cos(a.yaw - b.yaw) == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("encoding", ["rgb8", "bgr8", "rgba8", "bgra8"])
def test_colour_image_round_trip(encoding):
    rgb = np.random.default_rng(1).integers(0, 256, (6, 7, 3), dtype=np.uint8)
    msg = cdr(m.rgb_to_image(MAKE, rgb, encoding, 12.25, "cam"), "sensor_msgs/msg/Image")
    assert msg.encoding == encoding
    assert m.stamp_to_seconds(msg.header.stamp) == pytest.approx(12.25)
    np.testing.assert_array_equal(m.image_to_rgb(msg), rgb)


def test_bgra_puts_blue_first_on_the_wire():
    rgb = np.zeros((1, 1, 3), np.uint8)
    rgb[0, 0] = (10, 20, 30)
    msg = m.rgb_to_image(MAKE, rgb, "bgra8", 0.0, "cam")
    assert list(np.asarray(msg.data)) == [30, 20, 10, 255]


def test_d435_depth_is_millimetres_with_zero_invalid():
    depth = np.array([[0.5, np.nan], [1.2346, 70.0]], np.float32)
    msg = cdr(m.depth_to_image(MAKE, depth, "16UC1", 1.0, "cam"), "sensor_msgs/msg/Image")
    raw = np.frombuffer(bytes(msg.data), "<u2").reshape(2, 2)
    assert raw.tolist() == [[500, 0], [1235, 0]]  # NaN and out of range -> 0
    back = m.image_to_depth(msg)
    assert back.dtype == np.float32
    assert back[0, 0] == pytest.approx(0.5)
    assert math.isnan(back[0, 1])
    assert back[1, 0] == pytest.approx(1.235, abs=1e-6)
    assert math.isnan(back[1, 1])


def test_zed_depth_is_float_metres_with_nan_and_inf_invalid():
    depth = np.array([[0.5, np.nan], [np.inf, -1.0]], np.float32)
    raw = np.frombuffer(depth.astype("<f4").tobytes(), np.uint8)
    msg = MAKE("sensor_msgs/msg/Image", height=2, width=2, encoding="32FC1", step=8, data=raw)
    back = m.image_to_depth(cdr(msg, "sensor_msgs/msg/Image"))
    assert back[0, 0] == pytest.approx(0.5)
    assert np.isnan(back[0, 1]) and np.isnan(back[1, 0]) and np.isnan(back[1, 1])


def test_big_endian_and_padded_rows_are_read():
    depth = np.array([[1000, 2000, 3000]], ">u2")
    padded = np.zeros(8, np.uint8)
    padded[:6] = np.frombuffer(depth.tobytes(), np.uint8)
    msg = MAKE("sensor_msgs/msg/Image", height=1, width=3, encoding="16UC1", is_bigendian=1, step=8, data=padded)
    np.testing.assert_allclose(m.image_to_depth(msg), [[1.0, 2.0, 3.0]])


def test_unknown_encoding_and_truncated_image_are_user_errors():
    msg = MAKE("sensor_msgs/msg/Image", height=1, width=1, encoding="mono16", step=2, data=np.zeros(2, np.uint8))
    with pytest.raises(VinumError, match="mono16.*supported"):
        m.image_to_depth(msg)
    short = MAKE("sensor_msgs/msg/Image", height=2, width=2, encoding="rgb8", step=6, data=np.zeros(6, np.uint8))
    with pytest.raises(VinumError, match="truncated"):
        m.image_to_rgb(short)


def test_camera_info_round_trip():
    K = np.array([[615.0, 0.0, 320.5], [0.0, 616.0, 240.25], [0.0, 0.0, 1.0]])
    D = np.array([0.1, -0.2, 0.001, 0.002, 0.05])
    msg = cdr(m.intrinsics_to_camera_info(MAKE, K, D, 640, 480, 3.0, "cam"), "sensor_msgs/msg/CameraInfo")
    K2, D2 = m.camera_info_to_intrinsics(msg)
    np.testing.assert_allclose(K2, K)
    np.testing.assert_allclose(D2, D)
    assert (msg.width, msg.height, msg.distortion_model) == (640, 480, "plumb_bob")
    assert np.asarray(msg.p).reshape(3, 4)[0, 0] == 615.0


def test_uncalibrated_camera_info_is_a_user_error():
    with pytest.raises(VinumError, match="focal length"):
        m.camera_info_to_intrinsics(MAKE("sensor_msgs/msg/CameraInfo"))


def test_tf_message_round_trip():
    T = np.eye(4)
    c, s = math.cos(0.3), math.sin(0.3)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = [1.0, -2.0, 0.5]
    tfm = MAKE("tf2_msgs/msg/TFMessage", transforms=[m.transform_stamped_msg(MAKE, T, "odom", "base_link", 4.5)])
    back = cdr(tfm, "tf2_msgs/msg/TFMessage").transforms[0]
    assert (back.header.frame_id, back.child_frame_id) == ("odom", "base_link")
    np.testing.assert_allclose(m.transform_to_matrix(back.transform), T, atol=1e-12)


@given(x=st.floats(-100, 100), y=st.floats(-100, 100), yaw=st.floats(-math.pi, math.pi))
@settings(max_examples=50, deadline=None)
def test_planar_poses_round_trip_through_every_pose_message(x, y, yaw):
    pose = Pose2D(x, y, yaw)
    _pose_close(m.pose_stamped_to_pose2d(cdr(m.pose2d_to_pose_stamped(MAKE, pose, "map", 1.0), "geometry_msgs/msg/PoseStamped")), pose)
    odom = cdr(m.odometry_msg(MAKE, pose, 1.0, "odom", "base_link"), "nav_msgs/msg/Odometry")
    _pose_close(m.odometry_to_pose2d(odom), pose)
    assert odom.child_frame_id == "base_link"


def test_navigate_to_pose_goal_feedback_result_and_wire_types():
    goal = m.navigate_goal(MAKE, Pose2D(3.0, 1.0, 0.5), "map", 10.0)
    uuid = MAKE("unique_identifier_msgs/msg/UUID", uuid=np.arange(16, dtype=np.uint8))
    request = cdr(MAKE(f"{NAVIGATE_TO_POSE}_SendGoal_Request", goal_id=uuid, goal=goal), f"{NAVIGATE_TO_POSE}_SendGoal_Request")
    assert request.goal.pose.header.frame_id == "map"
    _pose_close(m.pose_stamped_to_pose2d(request.goal.pose), Pose2D(3.0, 1.0, 0.5))
    assert list(request.goal_id.uuid) == list(range(16))

    fb = m.navigate_feedback_msg(MAKE, Pose2D(2.0, 1.0, 0.4), "map", 11.0, 1.25, elapsed=3.5, eta=2.0, recoveries=1)
    wire = cdr(MAKE(f"{NAVIGATE_TO_POSE}_FeedbackMessage", goal_id=uuid, feedback=fb), f"{NAVIGATE_TO_POSE}_FeedbackMessage")
    feedback = m.navigate_feedback(wire.feedback)
    assert feedback["distance_remaining"] == pytest.approx(1.25)
    assert feedback["navigation_time"] == pytest.approx(3.5)
    assert feedback["eta"] == pytest.approx(2.0)
    assert feedback["recoveries"] == 1
    _pose_close(feedback["pose"], Pose2D(2.0, 1.0, 0.4))

    # Jazzy's NavigateToPose result defines only NONE; an abort carries the failing BT
    # node's code, e.g. FollowPath's FAILED_TO_MAKE_PROGRESS (105)
    assert MAKE.constant(f"{NAVIGATE_TO_POSE}_Result", "NONE") == 0
    result = m.navigate_result_msg(MAKE, 105, "controller timed out")
    aborted = MAKE.constant("action_msgs/msg/GoalStatus", "STATUS_ABORTED")
    wire = cdr(MAKE(f"{NAVIGATE_TO_POSE}_GetResult_Response", status=aborted, result=result), f"{NAVIGATE_TO_POSE}_GetResult_Response")
    status, info = m.navigate_result(wire.result, wire.status)
    assert status is TaskStatus.FAILED
    assert info == {"code": 105, "message": "controller timed out"}
    ok = m.navigate_result(m.navigate_result_msg(MAKE), MAKE.constant("action_msgs/msg/GoalStatus", "STATUS_SUCCEEDED"))
    assert ok == (TaskStatus.SUCCEEDED, {"code": 0, "message": "arrived"})


def test_goal_status_codes_map_to_task_status():
    gs = "action_msgs/msg/GoalStatus"
    expected = {
        "STATUS_UNKNOWN": TaskStatus.PENDING,
        "STATUS_ACCEPTED": TaskStatus.PENDING,
        "STATUS_EXECUTING": TaskStatus.ACTIVE,
        "STATUS_CANCELING": TaskStatus.ACTIVE,
        "STATUS_SUCCEEDED": TaskStatus.SUCCEEDED,
        "STATUS_CANCELED": TaskStatus.CANCELLED,
        "STATUS_ABORTED": TaskStatus.FAILED,
    }
    for name, status in expected.items():
        assert m.goal_status_to_task(MAKE.constant(gs, name)) is status


def test_prune_vine_goal_feedback_result_round_trip():
    vine = PruneRequest(7, 4.0, 1.5, 0.3)
    goal = cdr(m.prune_goal(MAKE, vine, "map", 20.0), f"{PRUNE_VINE}_Goal")
    assert m.prune_goal_request(goal) == vine
    assert goal.trunk_pose.header.frame_id == "map"
    phase = MAKE.constant(f"{PRUNE_VINE}_Feedback", "PHASE_CUTTING")
    fb = cdr(m.prune_feedback_msg(MAKE, phase, 2), f"{PRUNE_VINE}_Feedback")
    assert m.prune_feedback(fb) == {"phase": "cutting", "cuts_done": 2}
    succeeded = MAKE.constant("action_msgs/msg/GoalStatus", "STATUS_SUCCEEDED")
    res = cdr(m.prune_result_msg(MAKE, True, 0, "3 cuts"), f"{PRUNE_VINE}_Result")
    assert m.prune_result(res, succeeded) == (TaskStatus.SUCCEEDED, {"code": 0, "message": "3 cuts"})
    unreachable = MAKE.constant(f"{PRUNE_VINE}_Result", "UNREACHABLE")
    res = cdr(m.prune_result_msg(MAKE, False, unreachable, "trunk out of reach"), f"{PRUNE_VINE}_Result")
    status, info = m.prune_result(res, succeeded)
    assert status is TaskStatus.FAILED and info["code"] == unreachable


def test_operator_messages_round_trip():
    req = cdr(MAKE(f"{SET_BOOL}_Request", data=True), f"{SET_BOOL}_Request")
    assert req.data is True
    resp = cdr(MAKE(f"{SET_BOOL}_Response", success=True, message="paused"), f"{SET_BOOL}_Response")
    assert (resp.success, resp.message) == (True, "paused")
    assert cdr(MAKE("std_msgs/msg/Bool", data=True), "std_msgs/msg/Bool").data is True


def test_markers_for_tracks_detections_row_and_poses():
    tracks = [VineTrack(3, 1.0, 2.0, 5, 0.02, True), VineTrack(4, 2.0, 2.1, 1, 0.0, False)]
    dets = [TrunkDetection(1.0, 1.01, 2.0, 0.3)]
    row = RowLine((0.0, 2.0), (1.0, 0.0))
    markers = (
        m.track_markers(MAKE, tracks, "map", 1.0)
        + m.detection_markers(MAKE, dets, "map", 1.0)
        + m.row_markers(MAKE, row, "map", 1.0, half_length=5.0)
        + m.pose_markers(MAKE, [Pose2D(1.0, 1.2, 0.0)], "map", 1.0, "goals")
    )
    back = cdr(m.marker_array(MAKE, markers, 1.0, clear=True), "visualization_msgs/msg/MarkerArray").markers
    assert back[0].action == 3  # DELETEALL first
    cylinders = {mk.id: mk for mk in back if mk.ns == "vine_tracks"}
    assert set(cylinders) == {0, 1}  # marker ids by position in the message: tentative tracks have no vine number
    assert (cylinders[0].pose.position.x, cylinders[0].pose.position.y) == (1.0, 2.0)
    assert cylinders[0].color.g > cylinders[0].color.r  # confirmed: green
    labels = [mk.text for mk in back if mk.ns == "vine_labels"]
    assert labels == ["vine 3 (5)", "vine 4 (1)"]
    (line,) = [mk for mk in back if mk.ns == "row"]
    assert [(p.x, p.y) for p in line.points] == [(-5.0, 2.0), (5.0, 2.0)]
    (spheres,) = [mk for mk in back if mk.ns == "detections"]
    assert spheres.points[0].x == pytest.approx(1.01)
    (arrow,) = [mk for mk in back if mk.ns == "goals"]
    assert arrow.type == 0 and arrow.pose.position.y == pytest.approx(1.2)
    assert m.detection_markers(MAKE, [], "map", 1.0) == []


def test_tree_status_is_json_on_std_msgs_string():
    tree = TreeEvent("row", "t.yaml", (NodeInfo("1", None, "Mission", "Mission", "Sequence"), NodeInfo("2", "1", "Go", "Mission/Go", "NavigateTo")))
    tick = TickEvent(5, 2.5, "RUNNING", (NodeStatus("1", "RUNNING"), NodeStatus("2", "RUNNING", "1.2 m to go")), {"pose": Pose2D(1, 2, 0)})
    msg = cdr(m.string_msg(MAKE, m.tree_snapshot(tree, tick)), "std_msgs/msg/String")
    snap = json.loads(msg.data)
    assert snap["tree"] == "row" and snap["seq"] == 5 and snap["status"] == "RUNNING"
    assert snap["nodes"][1] == {"id": "2", "name": "Go", "path": "Mission/Go", "type": "NavigateTo", "parent": "1", "status": "RUNNING", "feedback": "1.2 m to go"}
    assert snap["mission"]["pose"] == {"x": 1, "y": 2, "yaw": 0}


def test_rgbd_frame_from_synced_messages():
    rgb = np.zeros((4, 5, 3), np.uint8)
    depth = np.full((4, 5), 2.0, np.float32)
    K = np.array([[100.0, 0, 2.5], [0, 100.0, 2.0], [0, 0, 1]])
    colour = m.rgb_to_image(MAKE, rgb, "bgra8", 1.0, "zed_left_camera_optical_frame")
    frame = m.rgbd_frame(colour, m.depth_to_image(MAKE, depth, "32FC1", 1.0, "x"), m.intrinsics_to_camera_info(MAKE, K, np.zeros(5), 5, 4, 1.0, "x"), np.eye(4))
    assert frame.shape == (4, 5) and frame.stamp == 1.0 and frame.frame_id == "zed_left_camera_optical_frame"
    np.testing.assert_allclose(frame.depth, 2.0)
    with pytest.raises(VinumError, match="aligned"):
        m.rgbd_frame(colour, m.depth_to_image(MAKE, np.ones((2, 2)), "32FC1", 1.0, "x"), m.intrinsics_to_camera_info(MAKE, K, np.zeros(5), 5, 4, 1.0, "x"), np.eye(4))
