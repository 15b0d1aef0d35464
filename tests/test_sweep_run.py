"""A sweep on local worker processes: every run reported once, a killed worker or driver loses nothing."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from sweep_helpers import SHORT, alive, local_workers, read_rows, short_keys, start_sweep, wait_for

from vinum_bt.cli import main
from vinum_bt.sweep import expand, load_spec
from vinum_bt.sweep.task import make_tasks, run_task


@pytest.mark.slow
@pytest.mark.parametrize("retries", [None, 0])
def test_a_worker_killed_mid_sweep_loses_no_result(tmp_path, retries):
    out = tmp_path / "out"
    driver = start_sweep(out, "--workers", "2", *(["--retries", str(retries)] if retries is not None else []))

    def mid_run() -> list[int]:
        """The workers other than the one that reported last: busy with a run. (The one that just reported may be dead
        before the driver hands it its next run: then nothing is lost, and nothing is run again.)"""
        rows = read_rows(out)
        last = rows[-1].worker.rsplit(":", 1)[1] if rows else None
        return [pid for pid in local_workers(driver.pid) if last is not None and str(pid) != last]

    victim = wait_for(mid_run, 180, "the first result, and a worker busy with a run")[0]  # 3 runs left, both workers busy
    os.kill(victim, signal.SIGKILL)
    output = driver.communicate(timeout=300)[0]
    rows = read_rows(out)
    assert sorted(r.key for r in rows) == sorted(short_keys()), "every combination exactly once"
    if retries is None:  # the default: run again on a fresh worker
        assert driver.returncode == 0, output
        assert all(r.outcome == "success" and r.exit_code == 0 for r in rows)
        (retried,) = [r for r in rows if r.attempts == 2]
        assert retried.worker.rsplit(":", 1)[1] != str(victim)
    else:  # no retries: reported as lost, and the sweep says so
        assert driver.returncode == 1, output
        (lost,) = [r for r in rows if r.outcome == "lost"]
        assert lost.exit_code is None and "worker process died (exit code -9)" in lost.error
        assert f"failed: {lost.variant}" in output
        assert all(r.outcome == "success" for r in rows if r is not lost)


@pytest.mark.slow
def test_resume_after_the_driver_is_killed_runs_only_the_missing_combinations(tmp_path, capsys):
    out = tmp_path / "out"
    driver = start_sweep(out, "--workers", "1")
    wait_for(lambda: read_rows(out), 180, "the first result")
    workers = local_workers(driver.pid)
    driver.send_signal(signal.SIGKILL)
    driver.communicate(timeout=30)
    results = out / "results.jsonl"
    before = results.read_text().splitlines()
    assert 1 <= len(before) < 4
    wait_for(lambda: not any(alive(pid) for pid in workers), 10, "the workers to die with their driver")
    with results.open("a") as f:
        f.write('{"key": "a torn last line, as a driver killed mid-write leaves')

    assert main(["sweep", str(SHORT), "--out", str(out), "--resume", "--workers", "2", "--no-progress"]) == 0
    assert f"{4 - len(before)} runs now, {len(before)} from before" in capsys.readouterr().out
    after = results.read_text().splitlines()
    assert after[: len(before)] == before, "the rows from before are kept as they were"
    assert sorted(r.key for r in read_rows(out)) == sorted(short_keys()), "every combination exactly once"

    assert main(["sweep", str(SHORT), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert "0 runs now, 4 from before" in capsys.readouterr().out
    assert results.read_text().splitlines() == after


def test_a_second_sweep_into_the_same_folder_needs_resume(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.jsonl").write_text('{"key": "x", "variant": "v", "tree": "t", "params": {}, "varied": {}, "scenario": "s", "profile": "p", "seed": 0, "outcome": "success"}\n')
    assert main(["sweep", str(SHORT), "--out", str(out), "--no-progress"]) == 2
    assert "already holds 1 results (hint: pass --resume" in capsys.readouterr().err


@pytest.mark.slow
def test_the_task_carries_its_files(tmp_path):
    """A worker elsewhere runs a spec's own scenario file: the task ships it (and the tree with its imports)."""
    folder = tmp_path / "spec"
    (folder / "trees").mkdir(parents=True)
    repo = Path(__file__).resolve().parent.parent
    for name in ("vineyard_row.yaml", *(f"subtrees/{p.name}" for p in (repo / "trees" / "subtrees").glob("*.yaml"))):
        (folder / "trees" / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / "trees" / name).write_text((repo / "trees" / name).read_text())
    (folder / "row.yaml").write_text((repo / "tests" / "fixtures" / "bench" / "three_vines.yaml").read_text())
    (folder / "spec.yaml").write_text("tree: trees/vineyard_row.yaml\nscenarios: [row.yaml]\nvariants:\n  paper: {params: {closed_loop: false}}\n")
    spec = load_spec(folder / "spec.yaml")
    (task,) = make_tasks(expand(spec), spec.base)
    for path in sorted(folder.rglob("*.yaml"), reverse=True):
        path.unlink()
    row = run_task(task)
    assert (row.outcome, row.visited, row.total, row.error) == ("success", 3, 3, "")
    assert row.scenario == "row.yaml" and row.tree == "trees/vineyard_row.yaml"
