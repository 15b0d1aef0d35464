"""Must-deliver records: a ledger, trial log or recording that fails mid-mission stops the run.

Each fault is made for real while ``vinum run`` is walking the row, from a watcher
thread: the file's descriptor is pointed at ``/dev/full`` (every write: ENOSPC, disk
full), the file is made immutable (``chattr +i``: writes fail even for root), or
another process's connection holds the ledger's SQLite lock. The run must then hold
the robot, stop, exit 3 with one line naming the file and the cause, and keep
everything committed before the fault. Viewers, by contrast, are best-effort.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from vinum_bt.cli import main
from vinum_bt.errors import RECORD_EXIT_CODE, RecordError
from vinum_bt.events import Arrived, GoalSent
from vinum_bt.mission.ledger import Ledger
from vinum_bt.runner.events import EventStream
from vinum_bt.types import VineStatus


def _fd_of(path: Path) -> int | None:
    """This process's open descriptor on ``path``, if any."""
    target = str(path.resolve())
    for name in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{name}") == target:
                return int(name)
        except OSError:
            continue
    return None


def _pruned(ledger: Path) -> int:
    if not ledger.is_file():
        return 0
    try:
        db = sqlite3.connect(f"file:{ledger}?mode=ro", uri=True, timeout=0.1)
        try:
            return int(db.execute("SELECT COUNT(*) FROM vines WHERE status='pruned'").fetchone()[0])
        finally:
            db.close()
    except sqlite3.Error:
        return 0


class _Fault(threading.Thread):
    """Wait for ``ready()`` to hold (the mission is mid-row), then ``inject()`` the fault once."""

    def __init__(self, ready: Callable[[], bool], inject: Callable[[], None]) -> None:
        super().__init__(daemon=True)
        self.ready, self.inject = ready, inject
        self.injected = threading.Event()
        self.done = threading.Event()

    def run(self) -> None:
        while not self.done.is_set():
            if self.ready():
                self.inject()
                self.injected.set()
                return
            time.sleep(0.01)


def _run(tmp_path: Path, fault: _Fault, *extra: str) -> int:
    fault.start()
    try:
        return main(["run", "--view", "none", "--out", str(tmp_path / "out"), "--max-time", "300", *extra])
    finally:
        fault.done.set()
        fault.join(5)


def _disk_full(path: Path) -> None:
    """Point this process's descriptor on ``path`` at /dev/full: every later write fails with ENOSPC."""
    fd = _fd_of(path)
    assert fd is not None, f"{path} is not open"
    full = os.open("/dev/full", os.O_WRONLY)
    os.dup2(full, fd)
    os.close(full)


def _assert_stopped(code: int, err: str, path: Path, cause: str) -> None:
    assert code == RECORD_EXIT_CODE == 3
    lines = [line for line in err.splitlines() if line.startswith("vinum: error:")]
    assert len(lines) == 1, err
    assert str(path) in lines[0] and cause in lines[0], lines[0]
    assert "Traceback" not in err


def _log_events(log: Path) -> list[dict]:
    return [json.loads(line) for line in log.read_text().splitlines() if line.strip()]


@pytest.mark.slow
def test_a_full_disk_under_the_trial_log_stops_the_mission_and_keeps_the_ledger(tmp_path, capsys) -> None:
    log, ledger = tmp_path / "trial.jsonl", tmp_path / "row.sqlite"
    fault = _Fault(lambda: log.is_file() and '"name":"pruned"' in log.read_text(), lambda: _disk_full(log))
    code = _run(tmp_path, fault, "--log", str(log), "--ledger", str(ledger))
    assert fault.injected.is_set()
    _assert_stopped(code, capsys.readouterr().err, log, "No space left on device")
    events = _log_events(log)  # every line written before the fault is whole
    assert sum(1 for e in events if e.get("name") == "pruned") >= 1
    records = Ledger.read(ledger)
    pruned = [r for r in records if r.status is VineStatus.PRUNED]
    assert 1 <= len(pruned) < 8  # the mission stopped mid-row, with what it did on disk


@pytest.mark.slow
def test_a_full_disk_under_the_recording_stops_the_mission(tmp_path, capsys) -> None:
    bag, ledger = tmp_path / "trial.mcap", tmp_path / "row.sqlite"
    fault = _Fault(lambda: _pruned(ledger) >= 1, lambda: _disk_full(bag))
    code = _run(tmp_path, fault, "--record", str(bag), "--ledger", str(ledger))
    assert fault.injected.is_set()
    _assert_stopped(code, capsys.readouterr().err, bag, "No space left on device")
    assert 1 <= sum(1 for r in Ledger.read(ledger) if r.status is VineStatus.PRUNED) < 8


@pytest.mark.slow
def test_a_locked_ledger_stops_the_mission_and_keeps_its_earlier_rows(tmp_path, capsys) -> None:
    ledger, log = tmp_path / "row.sqlite", tmp_path / "trial.jsonl"
    holder: list[sqlite3.Connection] = []

    def lock() -> None:  # another process's writer: holds the file's lock past the ledger's wait
        db = sqlite3.connect(str(ledger), isolation_level=None, check_same_thread=False)
        db.execute("BEGIN EXCLUSIVE")
        holder.append(db)

    fault = _Fault(lambda: _pruned(ledger) >= 2, lock)
    code = _run(tmp_path, fault, "--ledger", str(ledger), "--log", str(log))
    assert fault.injected.is_set()
    for db in holder:
        db.execute("ROLLBACK")
        db.close()
    _assert_stopped(code, capsys.readouterr().err, ledger, "database is locked")
    pruned_at_fault = [r.id for r in Ledger.read(ledger) if r.status is VineStatus.PRUNED]
    assert 2 <= len(pruned_at_fault) < 8
    ended = _log_events(log)[-1]  # the other records still say why the run ended
    assert ended["name"] == "run_ended" and ended["data"]["reason"] == "record_failed"
    assert str(ledger) in ended["data"]["error"]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("chattr") is None, reason="needs chattr")
def test_a_ledger_made_read_only_mid_row_stops_the_mission(tmp_path, capsys) -> None:
    ledger = tmp_path / "row.sqlite"
    frozen: list[Path] = []

    def freeze() -> None:  # immutable: even root cannot write (chmod would not stop root)
        for path in (ledger, Path(f"{ledger}-wal")):
            if path.exists() and subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0:
                frozen.append(path)

    fault = _Fault(lambda: _pruned(ledger) >= 2, freeze)
    try:
        code = _run(tmp_path, fault, "--ledger", str(ledger))
    finally:
        for path in frozen:
            subprocess.run(["chattr", "-i", str(path)], check=True)
    if not frozen:
        pytest.skip("this file system does not support chattr +i")
    err = capsys.readouterr().err
    assert code == RECORD_EXIT_CODE, err
    line = next(line for line in err.splitlines() if line.startswith("vinum: error:"))
    assert str(ledger) in line and "the ledger" in line
    assert len([r for r in Ledger.read(ledger) if r.status is VineStatus.PRUNED]) >= 2


def test_a_broken_viewer_is_dropped_with_a_warning_and_the_records_go_on(capsys) -> None:
    stream = EventStream()
    seen: list[str] = []
    failures: list[RecordError] = []
    stream.on_failure(failures.append)

    def broken_viewer(_event) -> None:
        raise ValueError("draw failed")

    stream.subscribe(broken_viewer)
    stream.subscribe(lambda e: seen.append(e.name), record=True)
    stream.publish(GoalSent(t=0.0, vine_id=1))
    stream.publish(Arrived(t=1.0, vine_id=1))
    assert seen == ["goal_sent", "arrived"] and failures == [] and stream.failure is None
    err = capsys.readouterr().err
    assert err.count("warning: viewer") == 1 and "broken_viewer" in err and "draw failed" in err


def test_a_failing_record_is_reported_at_once_and_dropped() -> None:
    stream = EventStream()
    failures: list[RecordError] = []
    stream.on_failure(failures.append)
    calls = []

    def log(event) -> None:
        calls.append(event.name)
        raise RecordError("the trial log", "/x/trial.jsonl", OSError(28, "No space left on device"))

    stream.subscribe(log, record=True)
    stream.publish(GoalSent(t=0.0, vine_id=1))
    stream.publish(Arrived(t=1.0, vine_id=1))
    assert calls == ["goal_sent"]
    assert [str(f) for f in failures] == ["cannot write the trial log /x/trial.jsonl: No space left on device (ENOSPC)"]
    assert stream.failure is failures[0]
