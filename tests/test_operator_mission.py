"""The operator in a running mission: leaf-safe pause/resume, e-stop, supervised confirmation."""

from __future__ import annotations

import time

import pytest
from field_helpers import SHORT_ROW, pruned_entries, run_mission

from vinum_bt.events import ConfirmRequested, Fault, GoalSent, OperatorDecision, PruneStarted
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.types import VineStatus
from vinum_bt.viz.dashboard import Dashboard
from vinum_bt.viz.tui import apply_key


@pytest.mark.slow
def test_pause_cancels_the_goal_and_the_tree_resumes_where_it_was(tmp_path):
    robot = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    seen = {"paused_at": None, "moved_while_paused": 0.0, "pose": None}

    def drive(event, operator):
        if isinstance(event, GoalSent) and event.data.get("vine_id") is not None and seen["paused_at"] is None:
            seen["paused_at"] = robot.clock.now()  # robot time: the mission clock stands still while held
            operator.pause(who="test")
        if event.kind == "tick" and seen["paused_at"] is not None and operator.paused:
            pose = robot.true_pose()
            if seen["pose"] is not None:
                seen["moved_while_paused"] += pose.distance_to(seen["pose"])
            seen["pose"] = pose
            if robot.clock.now() - seen["paused_at"] > 30.0:  # longer than the 20 s goal timeout
                operator.resume(who="test")

    result, events, records, history = run_mission(robot, tmp_path / "row.sqlite", params={"nav_timeout": 20.0}, on_event=drive)
    assert result.reason == "success"
    assert all(r.status is VineStatus.PRUNED for r in records) and len(records) == 4
    assert seen["moved_while_paused"] < 0.05  # the goal was cancelled: the robot stood still
    assert not [e for e in events if isinstance(e, Fault) and e.data.get("stage") == "navigate"]  # the pause timed nothing out
    decisions = [(h["who"], h["decision"]) for h in history if h["kind"] == "operator"]
    assert decisions == [("test", "pause"), ("test", "resume")]


@pytest.mark.slow
def test_an_estop_holds_the_mission_until_cleared(tmp_path):
    robot = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    state = {"stopped_at": None}
    prunes: list[int] = []
    send = robot.prune
    robot.prune = lambda vine: (prunes.append(vine.vine_id), send(vine))[1]

    def drive(event, operator):
        if isinstance(event, PruneStarted) and state["stopped_at"] is None:
            state["stopped_at"] = robot.clock.now()
            operator.estop(who="test")
        if event.kind == "tick" and operator.estopped and robot.clock.now() - state["stopped_at"] > 10.0:
            operator.clear_estop(who="test")

    result, events, records, history = run_mission(robot, tmp_path / "row.sqlite", on_event=drive)
    assert result.reason == "success" and all(r.status is VineStatus.PRUNED for r in records)
    assert pruned_entries(history) == {r.id: 1 for r in records}
    first = min(r.id for r in records)
    assert [h["kind"] for h in history if h["vine_id"] == first].count("prune_started") == 1  # written ahead once
    assert prunes.count(first) == 2  # the gate restarted the cut once
    assert [a.requested_id for a in robot.scoring.arrivals].count(first) == 1  # and the vine is scored once


@pytest.mark.slow
def test_supervised_pruning_waits_for_confirm_or_skip_and_journals_each_answer(tmp_path):
    robot = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    answers = iter(["confirm", "skip", None, "confirm"])  # None: leave it unanswered (timeout)

    def drive(event, operator):
        if isinstance(event, ConfirmRequested):
            what = next(answers)
            if what is not None:
                operator.answer(what, who="test")

    params = {"autonomy": "supervised", "confirm_timeout": 5.0, "confirm_policy": "skip"}
    result, events, records, history = run_mission(robot, tmp_path / "row.sqlite", params=params, on_event=drive)
    assert result.reason == "incomplete"  # two vines skipped by the operator: exit 4
    by_first_seen = sorted(records, key=lambda r: r.id)
    assert [r.status.value for r in by_first_seen] == ["pruned", "skipped", "skipped", "pruned"]
    assert by_first_seen[1].reason == "skipped by test"
    assert by_first_seen[2].reason == "skipped by timeout: no answer within 5 s"
    decisions = [(h["vine_id"], h["who"], h["decision"]) for h in history if h["kind"] == "operator"]
    assert [d[1:] for d in decisions] == [("test", "confirm"), ("test", "skip"), ("timeout", "skip"), ("test", "confirm")]
    assert [d[0] for d in decisions] == [r.id for r in by_first_seen]
    score = robot.score()
    assert score.visited == 4 and score.pruned == 2  # every vine reached, the arm never started on the skipped ones


@pytest.mark.slow
def test_a_timeout_policy_proceed_prunes_without_an_answer(tmp_path):
    robot = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    params = {"autonomy": "supervised", "confirm_timeout": 2.0, "confirm_policy": "proceed"}
    result, _, records, history = run_mission(robot, tmp_path / "row.sqlite", params=params)
    assert result.reason == "success" and all(r.status is VineStatus.PRUNED for r in records)
    assert [h["who"] for h in history if h["kind"] == "operator"] == ["timeout"] * 4


def _waits(events) -> list[float]:
    """Mission seconds from each confirmation request to its timeout."""
    asked = {e.data["vine_id"]: e.t for e in events if isinstance(e, ConfirmRequested)}
    return [e.t - asked[e.data["vine_id"]] for e in events if isinstance(e, OperatorDecision) and e.data["who"] == "timeout"]


@pytest.mark.slow
def test_a_confirmation_timeout_counts_in_the_operators_time_whatever_the_pace(tmp_path):
    params = {"autonomy": "supervised", "confirm_timeout": 0.5, "confirm_policy": "proceed"}
    _, unpaced, _, _ = run_mission(make_sim_robot(SHORT_ROW, "hyqreal", seed=0), tmp_path / "a.sqlite", params=params)
    start = time.monotonic()
    result, paced, _, _ = run_mission(make_sim_robot(SHORT_ROW, "hyqreal", seed=0), tmp_path / "b.sqlite", params=params, speed=20.0)
    wall = time.monotonic() - start
    assert result.reason == "success"
    # unpaced, nobody watches: the operator's time is mission time; at 20x, 0.5 operator seconds are 10 mission seconds
    assert unpaced and all(abs(w - 0.5) <= 0.11 for w in _waits(unpaced)), _waits(unpaced)
    assert paced and all(abs(w - 10.0) <= 0.11 for w in _waits(paced)), _waits(paced)
    assert wall >= 0.95 * result.duration / 20.0  # the simulator was held back to 20x real time


def test_terminal_keys_and_dashboard_messages_drive_the_operator():
    from vinum_bt.runner.operator import Operator

    operator = Operator()
    assert apply_key(operator, "p") == "pause" and operator.paused
    assert apply_key(operator, "r") == "resume" and not operator.paused
    assert apply_key(operator, "y") == "nothing is waiting for 'confirm'"
    assert apply_key(operator, "x") == ""
    dashboard = Dashboard(port=0, operator=operator)
    assert dashboard.control('{"type": "operator", "what": "estop"}') is None and operator.estopped
    operator.ask(7)
    assert dashboard.control('{"type": "operator", "what": "skip", "vine_id": 7}') is None
    assert operator.take_answer(7).what == "skip"
    assert "unknown operator input" in dashboard.control('{"type": "operator", "what": "launch"}')
    assert Dashboard(port=0, mode="replay", operator=operator).control('{"type": "operator", "what": "pause"}').startswith("this dashboard has no")
