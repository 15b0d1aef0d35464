"""Viewer frames: the derived facts every view shows, and replay giving the very same frames."""

from __future__ import annotations

from pathlib import Path

from fixtures.viz.trial import run_trial

from vinum_bt.runner.log import JsonlRecorder, read_log
from vinum_bt.trial import TrialState
from vinum_bt.viz.dashboard import Dashboard


def test_replay_of_a_recorded_log_reproduces_the_live_snapshots_exactly(tmp_path: Path) -> None:
    live = Dashboard(port=0, history=None)
    recorder = JsonlRecorder(tmp_path / "trial.jsonl", {})
    result, _ = run_trial(live, recorder)
    recorder.close()
    _, events = read_log(tmp_path / "trial.jsonl")
    replay = Dashboard(port=0, mode="replay", history=None)
    for event in events:
        replay(event)
    live_frames, replay_frames = live.frames, replay.frames
    assert len(live_frames) == result.ticks + 2  # the tree, one frame per tick, the end
    assert [f["seq"] for f in live_frames[1:-1]] == list(range(1, result.ticks + 1))
    assert live_frames[-1]["type"] == "ended" and live_frames[-1]["status"] == "SUCCESS" and live_frames[-1]["reason"] == "success"
    assert replay_frames == live_frames


def _frames():
    _, events = run_trial()
    state = TrialState()
    return [f for f in (state.feed(e) for e in events) if f is not None and f["type"] != "ended"], state


def test_counters_vines_and_progress_follow_the_mission() -> None:
    frames, state = _frames()
    by_seq = {f["seq"]: f for f in frames[1:]}
    early = by_seq[1]["summary"]
    assert early["confirmed"] == 1 and early["visited"] == 0 and early["row_heading_deg"] is None
    mid = by_seq[30]  # vine 0 pruned, approaching vine 1
    assert mid["summary"]["current_vine"] == 1 and mid["summary"]["visited"] == 1 and mid["summary"]["pruned"] == 1
    assert [v["status"] for v in mid["vines"]] == ["pruned", "pending", "pending", "pending"]
    assert mid["summary"]["row_heading_deg"] == 0.0 and 0.0 < mid["summary"]["progress"] < 0.5
    final = frames[-1]
    assert final["status"] == "SUCCESS"
    assert [(v["id"], v["status"]) for v in final["vines"]] == [(0, "pruned"), (1, "pruned"), (2, "skipped"), (3, "pruned")]
    assert final["vines"][2]["reason"] == "out of reach"
    assert all(abs(v["error_m"] - 0.0224) < 1e-3 for v in final["vines"])
    assert final["summary"]["progress"] == 1.0 and abs(final["summary"]["distance_m"] - 6.02) < 0.01
    assert [e["name"] for e in final["recent_events"]][-1] == "pruned"


def test_each_tick_carries_only_the_events_since_the_previous_one() -> None:
    frames, state = _frames()
    carried = [e for f in frames[1:] for e in f["new_events"]]
    # the runner's run_ended comes after the last tick: no later tick carries it
    assert carried == state.events[:-1] and len(carried) == 17
    assert state.events[-1]["name"] == "run_ended"
    fitted = next(f for f in frames[1:] if any(e["name"] == "row_fitted" for e in f["new_events"]))
    assert fitted["mission"]["row"]["direction"] == [1.0, 0.0]


def test_stage_and_vine_times_add_up_to_the_mission_time() -> None:
    frames, state = _frames()
    elapsed = frames[-1]["summary"]["elapsed_s"]
    assert abs(sum(state.stage_time.values()) - elapsed) < 1e-6 + 0.2  # FitRow ticks in zero time
    assert set(state.stage_time) == {"Search", "Approach", "Prune"}
    assert state.stage_time["Approach"] > state.stage_time["Prune"] > state.stage_time["Search"]
    assert sorted(state.vine_time) == [0, 1, 2, 3]


def test_missing_or_odd_mission_values_are_tolerated() -> None:
    state = TrialState()
    state.apply(
        {"kind": "tree", "tree_name": "t", "source": "", "meta": {}, "nodes": [{"id": "a", "parent": None, "name": "A", "path": "A", "type": "X", "ports": {}, "children": []}]}
    )
    state.apply({"kind": "mission", "t": 0.0, "name": "pruned", "data": {"vine": {"id": 7}}})
    frame = state.apply(
        {
            "kind": "tick",
            "seq": 1,
            "t": 0.0,
            "status": "RUNNING",
            "nodes": [["a", "RUNNING", ""]],
            "mission": {"row": "?", "goal": 3, "vines": {"7": {"id": 7, "x": 1, "y": 2, "status": "pruned"}}},
        }
    )
    assert frame["vines"] == [{"id": 7, "status": "pruned", "x": 1, "y": 2}]
    assert frame["summary"]["visited"] == 1 and frame["summary"]["row_heading_deg"] is None
    assert frame["summary"]["active"] == ["A"]
