"""Resuming a row from its ledger: pruned vines are never approached again, an interrupted cycle is finished once."""

from __future__ import annotations

import py_trees
import pytest
from field_helpers import SHORT_ROW, pruned_entries, run_mission

from vinum_bt.cli import main
from vinum_bt.events import PruneStarted, Resumed
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.types import VineStatus

pytestmark = pytest.mark.slow  # whole missions


def test_a_row_killed_mid_pruning_resumes_without_repeating_a_vine(tmp_path):
    path = tmp_path / "row.sqlite"
    started = []

    def kill_at_second_prune(event, _operator):
        if isinstance(event, PruneStarted):
            started.append(event.data["vine_id"])
            if len(started) == 2:
                raise KeyboardInterrupt  # the process dies with the arm working on vine 2

    first = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    result, _, records, history = run_mission(first, path, on_event=kill_at_second_prune)
    assert result.reason == "interrupted"
    by_status = {r.status for r in records}
    assert VineStatus.PRUNED in by_status and len(records) == 4
    open_cycle = [r for r in records if r.status is not VineStatus.PRUNED and r.attempts == 1]
    assert len(open_cycle) == 1  # written ahead: the cycle started and was never recorded done
    done_before = {r.id for r in records if r.status is VineStatus.PRUNED}

    py_trees.blackboard.Blackboard.clear()
    second = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    result, events, records, history = run_mission(second, path, resume=True)
    assert result.reason == "success"
    assert len(records) == 4 and all(r.status is VineStatus.PRUNED for r in records)  # no vine lost or added
    assert pruned_entries(history) == {r.id: 1 for r in records}  # each pruned exactly once
    resumed = [e.data["ledger_id"] for e in events if isinstance(e, Resumed)]
    assert set(resumed) == done_before
    # the vines pruned before were never approached again: the arm went only to the others
    arrivals = second.score().arrivals
    assert len(arrivals) == 4 - len(done_before)
    # the interrupted vine was finished in the second run: two starts, one completion
    interrupted = open_cycle[0].id
    kinds = [h["kind"] for h in history if h["vine_id"] == interrupted]
    assert kinds.count("prune_started") == 2 and [h["run"] for h in history if h["vine_id"] == interrupted and h["kind"] == "status"][-1] == 2


def test_vinum_run_resume_continues_the_row_and_vinum_ledger_prints_it(tmp_path, capsys):
    path = tmp_path / "row.sqlite"
    args = ["run", "--scenario", str(SHORT_ROW), "--view", "none", "--out", str(tmp_path / "out")]
    assert main(args + ["--ledger", str(path), "--max-time", "20"]) == 1  # stopped early (timeout)
    py_trees.blackboard.Blackboard.clear()
    assert main(args + ["--resume", str(path)]) == 0
    capsys.readouterr()
    assert main(["ledger", str(path), "--csv"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 5 and all(",pruned," in line for line in lines[1:])
    assert main(args + ["--ledger", str(path)]) == 2  # an existing ledger is never overwritten
    assert "already exists" in capsys.readouterr().err
