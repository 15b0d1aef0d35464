"""The whole mission over a live ROS 2 graph: ``vinum sim serve --ros2`` and ``vinum run --robot ros2``.

Each test runs the served simulator and the executive as separate processes on a
private DDS domain (tests/ros2_helpers.py), on a three-vine row; the test process
itself is the third ROS 2 process, watching the tree status, odometry and Nav2's goal
status, and calling the pause service.
"""

from __future__ import annotations

import json
import math
import signal

import pytest
from ros2_helpers import FIXTURES, Listener, Processes, ros_or_skip, wait_for

from vinum_bt.runner.log import read_log

rclpy = ros_or_skip()

pytestmark = pytest.mark.slow

RUN = ("run", "--robot", "ros2", "--profile", "hyqreal", "--view", "plain")
SIM_TIME = ("--ros-args", "-p", "use_sim_time:=true")


@pytest.fixture()
def procs(tmp_path):
    processes = Processes(tmp_path)
    yield processes
    processes.stop_all()


@pytest.fixture()
def listener():
    view = Listener(rclpy)
    yield view
    view.close()


def _serve(procs, scenario: str, *extra: str):
    return procs.start("serve", "sim", "serve", "--ros2", "--scenario", str(FIXTURES / f"{scenario}.yaml"), "--out", "serve", *extra)


def _goals(procs) -> list[dict]:
    return json.loads((procs.folder / "serve" / "served.json").read_text())["goals"]


def test_a_short_row_over_dds_succeeds_retrying_an_aborted_goal_and_a_third_process_sees_the_tree(procs, listener):
    server = _serve(procs, "three_vines_abort")
    run = procs.start("run", *RUN, "--out", "run", *SIM_TIME)
    assert run.wait(timeout=400) == 0, procs.output(run)
    assert server.wait(timeout=60) == 0, procs.output(server)
    out = procs.output(run)
    assert "vineyard_row: SUCCESS" in out and "terminate called" not in out
    score = json.loads((procs.folder / "serve" / "score.json").read_text())
    assert score["visited"] == 3 == score["total_vines"] and not score["visited_twice"]
    navigate = [g for g in _goals(procs) if g["kind"] == "navigate"]
    first = navigate[0]
    assert first["status"] == "aborted" and first["code"] == 208  # ComputePathToPose NO_VALID_PATH
    retry = navigate[1]
    assert retry["status"] == "succeeded" and math.dist(retry["goal"][:2], first["goal"][:2]) < 0.3
    assert [g["status"] for g in _goals(procs) if g["kind"] == "prune"] == ["succeeded"] * 3
    # the test's own node (a third process) received the tree status, up to the final SUCCESS
    wait_for(lambda: listener.statuses and listener.statuses[-1]["status"] == "SUCCESS", 10, "the final tree status")
    assert any(n["status"] == "RUNNING" for s in listener.statuses for n in s["nodes"])


def _moved(listener, seconds: float) -> float:
    """How far the base moved over the last ``seconds`` of simulated time (odometry)."""
    end = listener.odom[-1]
    start = next(o for o in reversed(listener.odom) if o[0] <= end[0] - seconds)
    return math.dist(start[1:], end[1:])


def test_pause_holds_the_robot_and_ctrl_c_cancels_the_goal_and_exits_130(procs, listener):
    server = _serve(procs, "three_vines")
    run = procs.start("run", *RUN, "--out", "run", *SIM_TIME)
    wait_for(lambda: listener.executing and len(listener.odom) > 40 and _moved(listener, 1.0) > 0.05, 120, "the robot walking to a goal")
    assert listener.set_paused(True) == "paused"
    t_paused = listener.odom[-1][0]
    wait_for(lambda: listener.odom[-1][0] > t_paused + 5.0, 60, "5 s of simulated time while paused")
    assert _moved(listener, 3.0) < 0.05  # held: less than 5 cm in the last 3 s
    assert listener.set_paused(False) == "resumed"
    wait_for(lambda: listener.executing and _moved(listener, 1.0) > 0.05, 60, "the robot walking again")
    # Ctrl-C well before the goal can end: a short correction step could succeed between
    # the test seeing it executing and the signal's cancel reaching the server
    wait_for(lambda: listener.executing and listener.remaining > 0.5, 120, "a goal with more than 0.5 m to go")
    run.send_signal(signal.SIGINT)
    assert run.wait(timeout=60) == 130, procs.output(run)
    assert "terminate called" not in procs.output(run)
    server.send_signal(signal.SIGINT)
    assert server.wait(timeout=60) == 130, procs.output(server)
    last = [g for g in _goals(procs) if g["kind"] == "navigate"][-1]
    assert last["status"] == "cancelled"  # the goal active at Ctrl-C, cancelled by the executive


def test_sigterm_mid_pruning_cancels_the_arm_goal_and_exits_130(procs, listener):
    server = _serve(procs, "three_vines")
    run = procs.start("run", *RUN, "--out", "run", *SIM_TIME)
    wait_for(lambda: listener.pruning, 180, "the arm pruning the first vine")
    run.send_signal(signal.SIGTERM)
    assert run.wait(timeout=60) == 130, procs.output(run)
    assert "terminate called" not in procs.output(run)
    server.send_signal(signal.SIGINT)
    assert server.wait(timeout=60) == 130, procs.output(server)
    prunes = [g for g in _goals(procs) if g["kind"] == "prune"]
    assert prunes and prunes[-1]["status"] == "cancelled"  # the arm's goal, cancelled by the executive


def test_a_camera_that_stops_publishing_fails_camera_healthy(procs):
    server = _serve(procs, "three_vines_camera_stop")
    run = procs.start("run", *RUN, "--out", "run", "--log", "events.jsonl", "--max-time", "300", *SIM_TIME)
    assert run.wait(timeout=400) == 1, procs.output(run)
    assert server.wait(timeout=60) == 1, procs.output(server)
    _, events = read_log(procs.folder / "events.jsonl")
    faults = [e.data["reason"] for e in events if getattr(e, "name", "") == "fault" and e.data.get("stage") == "camera"]
    assert faults and faults[-1].startswith("camera: ") and "stopping" in faults[-1]
