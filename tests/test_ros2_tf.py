"""The pure tf buffer: frame chains composed at a stamp, interpolated, and its errors;
and the per-robot interface files that name those frames."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vinum_bt.errors import Position, VinumError
from vinum_bt.robot.ros2.config import check_params, load_ros2_config
from vinum_bt.robot.ros2.tf import TransformTree, make_transform, matrix_to_quaternion, quaternion_to_matrix

FIXTURES = Path(__file__).parent / "fixtures" / "ros2"


def planar(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    return make_transform(np.array([x, y, z]), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))


quats = st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: sum(v * v for v in q) > 0.01)


@given(quats)
@settings(max_examples=100, deadline=None)
def test_quaternion_matrix_round_trip(q):
    R = quaternion_to_matrix(*q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(quaternion_to_matrix(*matrix_to_quaternion(R)), R, atol=1e-9)


@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-3, 3), st.floats(-3, 3))
@settings(max_examples=50, deadline=None)
def test_lookup_composes_the_chain_and_inverts(x, y, yaw, cam_yaw):
    tree = TransformTree()
    tree.add("map", "odom", planar(1.0, -1.0, 0.2), 0.0, static=True)
    tree.add("odom", "base_link", planar(x, y, yaw), 5.0)
    tree.add("base_link", "camera", planar(0.3, 0.0, cam_yaw, 0.5), 0.0, static=True)
    expected = planar(1.0, -1.0, 0.2) @ planar(x, y, yaw) @ planar(0.3, 0.0, cam_yaw, 0.5)
    np.testing.assert_allclose(tree.lookup("map", "camera", 5.0), expected, atol=1e-9)
    np.testing.assert_allclose(tree.lookup("camera", "map", 5.0), np.linalg.inv(expected), atol=1e-9)


def test_timed_edges_interpolate_at_the_image_stamp():
    tree = TransformTree()
    tree.add("odom", "base_link", planar(0.0, 0.0, 0.0), 1.0)
    tree.add("odom", "base_link", planar(2.0, 0.0, math.pi / 2), 2.0)
    T = tree.lookup("odom", "base_link", 1.25)
    assert T[0, 3] == pytest.approx(0.5)
    assert math.atan2(T[1, 0], T[0, 0]) == pytest.approx(math.pi / 8)


def test_out_of_order_samples_are_sorted():
    tree = TransformTree()
    tree.add("odom", "base_link", planar(2.0, 0.0, 0.0), 2.0)
    tree.add("odom", "base_link", planar(0.0, 0.0, 0.0), 1.0)
    assert tree.lookup("odom", "base_link", 1.5)[0, 3] == pytest.approx(1.0)


def test_extrapolation_and_missing_frames_are_lookup_errors():
    tree = TransformTree(cache_time=10.0, tolerance=0.1)
    tree.add("odom", "base_link", planar(0.0, 0.0, 0.0), 1.0)
    tree.add("odom", "base_link", planar(1.0, 0.0, 0.0), 2.0)
    assert tree.lookup("odom", "base_link", 2.05)[0, 3] == pytest.approx(1.0)
    with pytest.raises(LookupError, match="outside"):
        tree.lookup("odom", "base_link", 3.0)
    with pytest.raises(LookupError, match="no tf path"):
        tree.lookup("map", "base_link", 1.0)


def test_history_is_bounded_by_cache_time():
    tree = TransformTree(cache_time=1.0)
    for i in range(50):
        tree.add("odom", "base_link", planar(0.1 * i, 0.0, 0.0), 0.1 * i)
    with pytest.raises(LookupError):
        tree.lookup("odom", "base_link", 0.5)
    assert tree.lookup("odom", "base_link", 4.85)[0, 3] == pytest.approx(4.85)


@pytest.mark.parametrize(("robot", "colour", "depth"), [("aliengo", "rgb8", "16UC1"), ("hyqreal", "bgra8", "32FC1")])
def test_builtin_interface_files_load(robot, colour, depth):
    cfg = load_ros2_config(robot)
    assert cfg["robot"] == robot
    assert (cfg["camera.colour_encoding"], cfg["camera.depth_encoding"]) == (colour, depth)
    assert not cfg.topic("camera.colour_topic").startswith("/")  # relative: one namespace per robot


def test_bad_interface_file_names_every_problem_with_its_position():
    with pytest.raises(VinumError) as err:
        load_ros2_config(FIXTURES / "bad_interface.yaml")
    text = str(err.value)
    assert "bad_interface.yaml:5:7: error: unknown key 'camera.colour_topc' (hint: did you mean 'colour_topic'?)" in text
    assert "missing 'camera.colour_topic'" not in text  # the typo is one problem, not two
    assert "bad_interface.yaml:6:23: error: camera.depth_encoding must be one of 16UC1, 32FC1; got '16UC2'" in text
    assert "bad_interface.yaml:7:18: error: camera.sync_slop must be a number, got 'fast'" in text
    assert "bad_interface.yaml:3:5: error: missing section 'frames'" in text and "frames.map" not in text  # once per section


def test_command_line_overrides_are_checked_as_the_file_is():
    """What the adapter does with the node's parameters after ``--ros-args -p name:=value``."""
    params = load_ros2_config("hyqreal").params
    assert check_params(params, Position("--ros-args -p")) == params
    with pytest.raises(VinumError) as err:
        check_params({**params, "camera.sync_slop": -1.0, "odom_qos": "relable"}, Position("--ros-args -p"))
    assert [d.format() for d in err.value.diagnostics] == [
        "--ros-args -p: error: camera.sync_slop must be positive, got -1.0",
        "--ros-args -p: error: odom_qos must be one of sensor_data, reliable, latched; got 'relable' (hint: did you mean 'reliable'?)",
    ]
