"""SimRobot as the robot port: tasks, clock, pruning, halt, and the ground-truth scoring."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from vinum_bt.errors import VinumError
from vinum_bt.robot.interface import PruneRequest, Robot, Steppable
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.tasks import TaskStatus
from vinum_bt.types import Pose2D

REPO = Path(__file__).resolve().parent.parent
DEFAULT = REPO / "config/scenarios/default_row.yaml"
HYQ = REPO / "config/robots/hyqreal.yaml"
FIX = Path(__file__).parent / "fixtures" / "sim"


def _desired_goal(robot, vine) -> Pose2D:
    """The base pose that puts the arm base exactly d beside ``vine`` (row along +x, robot on -y)."""
    d = robot.profile.approach_offset
    mx, my = robot.profile.arm_mount
    return Pose2D(vine.x - mx, vine.y - d - my, 0.0)


def _run(robot, task, limit: float = 60.0) -> TaskStatus:
    t = 0.0
    while not task.status().done and t < limit:
        robot.advance(0.1)
        t += 0.1
    return task.status()


def test_sim_robot_is_a_steppable_robot_port() -> None:
    with make_sim_robot(DEFAULT, HYQ) as robot:
        assert isinstance(robot, Robot) and isinstance(robot, Steppable)
        assert robot.clock.now() == 0.0
        robot.advance(0.35)
        assert robot.clock.now() == pytest.approx(0.35)


def test_unknown_override_is_a_user_error() -> None:
    with pytest.raises(VinumError, match="unknown simulator option"):
        make_sim_robot(DEFAULT, HYQ, colour="red")


def test_navigate_succeeds_and_base_pose_is_the_estimate() -> None:
    with make_sim_robot(DEFAULT, HYQ, seed=2) as robot:
        goal = Pose2D(1.0, -0.9, 0.0)
        task = robot.navigate(goal)
        assert task.status() is TaskStatus.ACTIVE and task.feedback()["distance_remaining"] > 2.0
        assert _run(robot, task) is TaskStatus.SUCCEEDED
        assert task.result()["code"] == 0
        assert robot.base_pose().distance_to(goal) <= robot.profile.motion.goal_tolerance + 1e-9
        # with the error model on the truth differs from what the port reports
        assert robot.true_pose() != robot.base_pose()


def test_a_new_goal_preempts_and_cancel_stops() -> None:
    with make_sim_robot(DEFAULT, HYQ, noise=False) as robot:
        first = robot.navigate(Pose2D(3.0, -1.0, 0.0))
        robot.advance(1.0)
        second = robot.navigate(Pose2D(-4.0, -1.0, 0.0))
        assert first.status() is TaskStatus.CANCELLED and first.result()["message"] == "preempted"
        robot.advance(0.5)
        second.cancel()
        assert second.status() is TaskStatus.CANCELLED
        here = robot.base_pose()
        robot.advance(2.0)
        assert robot.base_pose() == here


def test_invalid_goal_fails_the_task() -> None:
    with make_sim_robot(DEFAULT, HYQ) as robot:
        task = robot.navigate(Pose2D(math.nan, 0.0, 0.0))
        assert task.status() is TaskStatus.FAILED


def test_prune_takes_its_duration_and_halt_cancels() -> None:
    with make_sim_robot(DEFAULT, HYQ) as robot:
        task = robot.prune(PruneRequest(0, 0.0, 0.0))
        duration = robot.profile.pruning.duration
        robot.advance(duration - 0.2)
        assert task.status() is TaskStatus.ACTIVE
        robot.advance(0.3)
        assert task.status() is TaskStatus.SUCCEEDED
        again = robot.prune(PruneRequest(1, 0.8, 0.0))
        walk = robot.navigate(Pose2D(2.0, -1.0, 0.0))
        robot.halt()
        assert again.status() is TaskStatus.CANCELLED and walk.status() is TaskStatus.CANCELLED


def test_pruning_can_fail() -> None:
    with make_sim_robot(DEFAULT, FIX / "always_fails.yaml") as robot:
        task = robot.prune(PruneRequest(0, 0.0, 0.0))
        assert _run(robot, task) is TaskStatus.FAILED
        assert "failed" in task.result()["message"]


def test_perfect_arrival_scores_zero_and_a_drifted_one_its_true_offset() -> None:
    with make_sim_robot(DEFAULT, HYQ, noise=False) as robot:
        seen = []
        robot.on_arrival(seen.append)
        vine = robot.layout.targets[0]
        robot.base.true = robot.base.believed = _desired_goal(robot, vine)
        a = robot.scoring.arrive(0.0, PruneRequest(7, vine.x, vine.y), robot.true_pose(), robot.base_pose())
        assert a.vine_id == vine.id and a.requested_id == 7 and a.error_m == pytest.approx(0.0, abs=1e-9)
        assert a.heading_error_rad == pytest.approx(0.0, abs=1e-9)
        # the truth 12 cm along the row and 5 cm off it: that is the error, whatever the robot believes
        g = _desired_goal(robot, robot.layout.targets[1])
        robot.base.true = Pose2D(g.x + 0.12, g.y + 0.05, 0.1)
        robot.prune(PruneRequest(8, robot.layout.targets[1].x, robot.layout.targets[1].y))
        b = robot.scoring.arrivals[-1]
        mx = robot.profile.arm_mount[0]
        arm = (g.x + 0.12 + mx * math.cos(0.1), g.y + 0.05 + mx * math.sin(0.1))
        want = (robot.layout.targets[1].x, robot.layout.targets[1].y - robot.profile.approach_offset)
        assert b.error_m == pytest.approx(math.hypot(arm[0] - want[0], arm[1] - want[1]), abs=1e-9)
        assert b.heading_error_rad == pytest.approx(0.1)
        assert [s.requested_id for s in seen] == [7, 8]


def test_report_counts_skipped_twice_and_false_vines(tmp_path: Path) -> None:
    with make_sim_robot(REPO / "config/scenarios/false_positives.yaml", HYQ, noise=False) as robot:
        v0, v1 = robot.layout.targets[:2]
        stake = robot.layout.stakes[0]
        # the arm truly beside v0, v1, v1 again, a stake; then far from everything, asked for nothing
        stands = [(v0, v0), (v1, v1), (v1, v1), (stake, stake), (None, None)]
        for k, (beside, asked) in enumerate(stands):
            pose = _desired_goal(robot, beside) if beside is not None else Pose2D(50.0, 50.0, 0.0)
            robot.base.true = Pose2D(pose.x + 0.05, pose.y, pose.yaw)
            robot.prune(PruneRequest(k, asked.x, asked.y) if asked is not None else PruneRequest(k, 40.0, 40.0))
        report = robot.score()
        assert report.visited == 2 and report.total_vines == len(robot.layout.targets)
        assert report.skipped == [t.id + 1 for t in robot.layout.targets[2:]]  # numbers along the row: #3 ...
        assert report.visited_twice == [2] == [v1.id + 1]
        assert report.false_vines == 2
        assert len(report.errors_m) == 2  # first visits of true vines only
        table = report.table()
        assert "vines visited" in table and f"2/{report.total_vines}" in table and "cm" in table
        js, png = report.write(tmp_path)
        data = json.loads(js.read_text())
        assert data["visited"] == 2 and data["false_vines"] == 2 and len(data["arrivals"]) == 5
        assert png.stat().st_size > 10_000


def test_an_arrival_is_scored_where_the_arm_truly_stands_not_where_the_request_says() -> None:
    with make_sim_robot(DEFAULT, HYQ, noise=False) as robot:
        last = robot.layout.targets[-1]
        g = _desired_goal(robot, last)
        robot.base.true = Pose2D(g.x + 0.03, g.y, 0.0)
        # the request in a map frame drifted 0.45 m by the row's end: still this vine, 3 cm off
        a = robot.scoring.arrive(0.0, PruneRequest(9, last.x - 0.45, last.y + 0.1), robot.true_pose(), robot.base_pose())
        assert a.vine_id == last.id and a.error_m == pytest.approx(0.03, abs=1e-9)
        # 35 cm short of it, beside no vine: scored against the vine asked for, as the paper measures it
        robot.base.true = Pose2D(g.x - 0.35, g.y, 0.0)
        c = robot.scoring.arrive(0.5, PruneRequest(9, last.x - 0.1, last.y), robot.true_pose(), robot.base_pose())
        assert c.vine_id == last.id and c.error_m == pytest.approx(0.35, abs=1e-9)
        # the same spot facing back down the row: the trunk is on the arm's wrong side
        robot.base.true = Pose2D(last.x + robot.profile.arm_mount[0], last.y - robot.profile.approach_offset, math.pi)
        b = robot.scoring.arrive(1.0, PruneRequest(9, last.x, last.y), robot.true_pose(), robot.base_pose())
        assert b.false_vine and robot.score().false_vines == 1 and robot.score().visited_twice == [last.id + 1]


def test_two_rows_scores_against_the_row_on_the_robots_side() -> None:
    with make_sim_robot(REPO / "config/scenarios/two_rows.yaml", HYQ, noise=False) as robot:
        row1 = [t for t in robot.layout.targets if t.row == 1]
        vine = row1[0]
        d = robot.profile.approach_offset
        mx = robot.profile.arm_mount[0]
        # standing in the alley, below row 1, facing +x with the arm (left) towards it
        robot.base.true = Pose2D(vine.x - mx, vine.y - d, 0.0)
        robot.prune(PruneRequest(1, vine.x, vine.y))
        assert robot.scoring.arrivals[-1].vine_id == vine.id
        assert robot.scoring.arrivals[-1].error_m == pytest.approx(0.0, abs=1e-9)
