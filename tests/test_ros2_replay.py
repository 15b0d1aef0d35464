"""Bag replay: frames written as a robot's camera topics come back through the robot
port with the same pixels, depth (in metres), intrinsics and camera pose."""

from __future__ import annotations

import numpy as np
import pytest

from vinum_bt.errors import VinumError
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import PruneRequest
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.robot.replay import ReplayRobot, find_topic, make_replay_robot
from vinum_bt.robot.ros2.config import load_ros2_config
from vinum_bt.robot.ros2.simbag import RgbdBagWriter, pose_matrix
from vinum_bt.tasks import TaskStatus
from vinum_bt.types import Pose2D

# camera optical frame (z forward, x right, y down) looking along the base's +x
R_BASE_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _frames(n: int) -> list[tuple[RGBDFrame, Pose2D]]:
    rng = np.random.default_rng(3)
    T_base_cam = np.eye(4)
    T_base_cam[:3, :3] = R_BASE_OPTICAL
    T_base_cam[:3, 3] = [0.3, 0.0, 0.6]
    K = np.array([[300.0, 0, 40.0], [0, 300.0, 30.0], [0, 0, 1]])
    out = []
    for i in range(n):
        base = Pose2D(0.5 * i, 0.1 * i, 0.05 * i)
        depth = rng.uniform(0.5, 6.0, (60, 80)).astype(np.float32)
        depth[0, :5] = np.nan
        rgb = rng.integers(0, 256, (60, 80, 3), dtype=np.uint8)
        frame = RGBDFrame(stamp=100.0 + 0.1 * i, rgb=rgb, depth=depth, K=K, T_map_camera=pose_matrix(base) @ T_base_cam, distortion=np.array([0.01, 0, 0, 0, 0]), frame_id="cam")
        out.append((frame, base))
    return out


def _profile(name: str) -> RobotProfile:
    return RobotProfile(name=name, approach_offset=1.0, arm_mount=(0.0, 0.3))


@pytest.mark.parametrize(("robot", "storage", "depth_tol"), [("aliengo", "mcap", 5e-4), ("hyqreal", "sqlite3", 0.0)])
def test_replayed_frames_equal_the_recorded_ones(tmp_path, robot, storage, depth_tol):
    config = load_ros2_config(robot)
    bag = tmp_path / "bag"
    writer = RgbdBagWriter(bag, config, storage)
    recorded = _frames(5)
    for frame, base in recorded:
        writer.write_pose(base, frame.stamp)
        writer.write_frame(frame, base)
    writer.close()

    replay = make_replay_robot(bag, _profile(robot))
    frames = list(replay.frames())
    assert len(frames) == len(recorded)
    for got, (want, _base) in zip(frames, recorded):
        assert got.stamp == pytest.approx(want.stamp)
        np.testing.assert_array_equal(got.rgb, want.rgb)
        assert np.array_equal(np.isnan(got.depth), np.isnan(want.depth))
        np.testing.assert_allclose(got.depth, want.depth, atol=depth_tol, equal_nan=True)
        np.testing.assert_allclose(got.K, want.K)
        np.testing.assert_allclose(got.distortion, want.distortion)
        np.testing.assert_allclose(got.T_map_camera, want.T_map_camera, atol=1e-9)
        assert got.frame_id == config["frames.camera"]
    last = replay.base_pose()
    assert (last.x, last.y) == pytest.approx((recorded[-1][1].x, recorded[-1][1].y))
    replay.close()


def test_replay_is_steppable_and_tasks_follow_the_recording(tmp_path):
    config = load_ros2_config("hyqreal")
    bag = tmp_path / "bag"
    writer = RgbdBagWriter(bag, config)
    for frame, base in _frames(10):
        writer.write_pose(base, frame.stamp)
        writer.write_frame(frame, base)
    writer.close()
    replay = ReplayRobot(bag, _profile("hyqreal"), config)
    assert replay.frame() is None
    assert replay.clock.now() == pytest.approx(100.0)
    reached = replay.navigate(Pose2D(2.0, 0.4, 0.0))  # the recording passes here at t=100.4
    replay.advance(0.05)
    assert replay.frame() is not None and replay.frame().stamp == pytest.approx(100.0)
    assert reached.status() is TaskStatus.ACTIVE
    assert reached.feedback()["distance_remaining"] > 1.0
    while not reached.status().done:
        replay.advance(0.1)
    assert reached.status() is TaskStatus.SUCCEEDED
    assert "recorded robot reached" in reached.result()["message"]
    assert replay.clock.now() == pytest.approx(100.45, abs=0.06)
    never = replay.navigate(Pose2D(50.0, 50.0, 0.0))
    for _ in range(20):
        replay.advance(0.1)
    assert never.status() is TaskStatus.FAILED
    assert "recording ends" in never.result()["message"]
    pruned = replay.prune(PruneRequest(3, 1.0, 1.0))
    assert pruned.status() is TaskStatus.SUCCEEDED and pruned.result()["dry_run"] is True
    replay.close()


def test_bags_without_the_camera_topics_are_user_errors(tmp_path):
    with pytest.raises(VinumError, match="bag not found"):
        make_replay_robot(tmp_path / "missing", _profile("aliengo"))
    bag = tmp_path / "zed"
    writer = RgbdBagWriter(bag, load_ros2_config("hyqreal"))
    frame, base = _frames(1)[0]
    writer.write_pose(base, frame.stamp)
    writer.write_frame(frame, base)
    writer.close()
    with pytest.raises(VinumError, match="no colour topic 'camera/color/image_raw'.*zed_node"):
        make_replay_robot(bag, _profile("aliengo"))  # a ZED bag read with the D435 topics


def test_relative_topics_match_namespaced_recordings():
    topics = ["/hyqreal/odom", "/tf", "/hyqreal/zed/zed_node/left/camera_info"]
    assert find_topic(topics, "odom") == "/hyqreal/odom"
    assert find_topic(topics, "tf") == "/tf"
    assert find_topic(topics, "zed/zed_node/left/camera_info") == "/hyqreal/zed/zed_node/left/camera_info"
    assert find_topic(["/a/odom", "/b/odom"], "odom") is None
