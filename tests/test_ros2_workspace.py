"""The ROS 2 interface build and look-up: one-line errors, and the generated types are Jazzy's."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from vinum_bt.errors import VinumError
from vinum_bt.robot.ros2 import workspace


def _vinum(*argv: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vinum_bt", *argv], capture_output=True, text=True, env=env, timeout=120)


def test_a_missing_prefix_is_one_line_naming_the_build_command(tmp_path, monkeypatch):
    monkeypatch.setattr(workspace, "_importable", lambda package: False)
    with pytest.raises(VinumError) as err:
        workspace.activate(tmp_path / "nowhere")
    text = str(err.value)
    assert len(text.splitlines()) == 1 and "not built" in text and "vinum ros2 build-interfaces" in text


@pytest.mark.slow
def test_no_cmake_or_no_compiler_is_one_line_and_exit_2(tmp_path):
    env = dict(os.environ, PATH=str(tmp_path))  # neither cmake nor a compiler on PATH
    done = _vinum("ros2", "build-interfaces", "--prefix", str(tmp_path / "prefix"), env=env)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "no cmake found" in lines[0] and "apt-get install cmake" in lines[0]
    (tmp_path / "cmake").symlink_to("/bin/true")
    done = _vinum("ros2", "build-interfaces", "--prefix", str(tmp_path / "prefix"), env=env)
    assert done.returncode == 2 and "no C compiler found" in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_the_wheels_cmake_files_are_pointed_at_this_interpreter(tmp_path):
    import sysconfig

    cmake = tmp_path / "share" / "pkg" / "cmake"
    cmake.mkdir(parents=True)
    bad = cmake / "export_pkg__rosidl_generator_pyExport.cmake"
    bad.write_text('INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp311-cp311/include/python3.11;/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"\n')
    assert workspace.fix_wheel_cmake_files(tmp_path) == 1
    text = bad.read_text()
    assert "/opt/python" not in text and sysconfig.get_paths()["include"] in text
    assert workspace.fix_wheel_cmake_files(tmp_path) == 0  # idempotent


def test_generated_navigate_to_pose_is_jazzys_definition_with_the_same_type_hash():
    pytest.importorskip("rclpy", reason="rclpy is not installed: pip install '.[ros]'")
    workspace.activate()
    from nav2_msgs.action import NavigateToPose

    from vinum_bt.robot.ros2.types import NAVIGATE_TO_POSE, jazzy_typestore

    assert NavigateToPose.Result.NONE == 0
    assert NavigateToPose.Goal.get_fields_and_field_types() == {"pose": "geometry_msgs/PoseStamped", "behavior_tree": "string"}
    assert NavigateToPose.Result.get_fields_and_field_types() == {"error_code": "uint16", "error_msg": "string"}
    import nav2_msgs

    described = json.loads((workspace.Path(nav2_msgs.__file__).parents[4] / "share" / "nav2_msgs" / "action" / "NavigateToPose.json").read_text())
    hashes = {h["type_name"]: h["hash_string"] for h in described["type_hashes"]}
    store = jazzy_typestore()
    for part in ("Goal", "Result", "Feedback"):  # rosidl's hash == rosbags' independent RIHS01 of the same definition
        assert hashes[f"{NAVIGATE_TO_POSE}_{part}"] == store.hash_rihs01(f"{NAVIGATE_TO_POSE}_{part}")
