"""Each injected fault ends with the row completed or a clear stop, the right ledger entries, no vine pruned twice."""

from __future__ import annotations

import pytest
from field_helpers import FIELD, SHORT_ROW, pruned_entries, run_mission

from vinum_bt.errors import VinumError
from vinum_bt.events import Fault as FaultEvent
from vinum_bt.events import GoalSent
from vinum_bt.robot.sim import load_scenario, make_sim_robot
from vinum_bt.robot.sim.faults import Fault, FaultyRobot
from vinum_bt.types import VineStatus


def _run(tmp_path, faults, **kw):
    robot = FaultyRobot(make_sim_robot(SHORT_ROW, "hyqreal", seed=0), faults)
    result, events, records, history = run_mission(robot, tmp_path / "row.sqlite", **kw)
    assert all(n == 1 for n in pruned_entries(history).values())  # never pruned twice
    assert not robot.score().visited_twice
    return robot, result, events, {r.id: r for r in records}


def _faults(events, stage=None):
    return [e.data["reason"] for e in events if isinstance(e, FaultEvent) and (stage is None or e.stage == stage)]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fault", "stage", "reason"),
    [
        (Fault("goal_abort", at=0.0, count=2), "navigate", "aborted"),
        (Fault("stuck", at=20.0, duration=15.0), "navigate", "stuck: no progress"),
        (Fault("prune_fail", count=1), "prune", "the cut did not complete"),
        (Fault("clock_jump", at=25.0, jump=300.0), "clock", "jumped by +300"),
        (Fault("depth_nan", at=0.0, duration=3.0), None, None),
        (Fault("fog", region=(-0.5, -3.0, 1.5, 3.0), density=3.0), None, None),
    ],
)
def test_a_transient_fault_is_ridden_out_and_every_vine_pruned_once(tmp_path, fault, stage, reason):
    robot, result, events, records = _run(tmp_path, [fault])
    assert result.reason == "success"
    assert robot.log, "the fault never struck"
    assert len(records) == 4 and all(r.status is VineStatus.PRUNED for r in records.values())
    assert all(r.arrival_error_m is not None for r in records.values())
    if reason is not None:
        assert any(reason in text for text in _faults(events, stage))


@pytest.mark.slow
def test_a_goal_aborted_on_every_try_skips_that_vine_with_a_reason(tmp_path):
    # backstep 0: without the re-look (tests/test_backstep.py) the vine is skipped at once
    robot, result, events, records = _run(tmp_path, [Fault("goal_abort", at=0.0, count=3)], params={"backstep": 0.0})
    assert result.reason == "incomplete"
    statuses = sorted(r.status.value for r in records.values())
    assert statuses == ["pruned", "pruned", "pruned", "skipped"]
    skipped = next(r for r in records.values() if r.status is VineStatus.SKIPPED)
    assert skipped.reason == "unreachable"
    # retries were spaced by the backoff: 2 s, then 4 s of mission time
    sent = [e.t for e in events if isinstance(e, GoalSent)][:3]
    assert sent[1] - sent[0] >= 2.0 and sent[2] - sent[1] >= 4.0


@pytest.mark.slow
def test_a_pruning_cycle_failing_every_time_records_the_vine_failed(tmp_path):
    _, result, _, records = _run(tmp_path, [Fault("prune_fail", count=2)])
    assert result.reason == "incomplete"
    failed = [r for r in records.values() if r.status is VineStatus.FAILED]
    assert len(failed) == 1 and failed[0].reason == "pruning failed" and failed[0].attempts == 2
    assert sum(r.status is VineStatus.PRUNED for r in records.values()) == 3


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["camera_stop", "depth_nan"])
def test_a_camera_gone_for_good_stops_the_row_with_a_clear_fault(tmp_path, kind):
    _, result, events, records = _run(tmp_path, [Fault(kind, at=30.0)], max_time=300.0)
    assert result.reason == "failure"  # not a hang, not a false "row complete"
    assert "row_complete" not in [e.name for e in events]
    camera = _faults(events, "camera")
    assert camera and camera[-1].startswith("camera: ") and "stopping" in camera[-1]
    assert all(r.status in (VineStatus.PRUNED, VineStatus.PENDING) for r in records.values())


@pytest.mark.slow
def test_no_camera_from_the_start_fails_the_initial_search(tmp_path):
    _, result, events, records = _run(tmp_path, [Fault("camera_stop", at=0.0)], max_time=120.0)
    assert result.reason == "failure" and not records
    assert _faults(events, "initial_search")


def test_a_scenario_faults_list_wraps_the_simulator(tmp_path):
    scenario = load_scenario(FIELD / "faulty_row.yaml")
    assert [f.kind for f in scenario.faults] == ["goal_abort", "fog"]
    robot = make_sim_robot(FIELD / "faulty_row.yaml", "hyqreal")
    assert isinstance(robot, FaultyRobot) and robot.faults == list(scenario.faults)


def test_a_bad_faults_list_names_the_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nrows: {vines: 3}\nfaults:\n  - {kind: camera_stops, at: 1}\n  - {kind: stuck, at: -2}\n")
    with pytest.raises(VinumError) as caught:
        load_scenario(bad)
    text = str(caught.value)
    assert f"{bad}:4:" in text and "camera_stops" in text and "did you mean" in text or "camera_stop" in text
    assert f"{bad}:5:" in text
