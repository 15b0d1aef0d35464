"""Crash safety: SIGKILL a running mission at random moments, resume, and check the ledger.

The mission process is killed several times (bounded: a few seconds of running in all)
and resumed from its ledger each time; in the end every vine must be pruned exactly once
and the ledger must hold one record per vine -- none lost, none duplicated.
"""

from __future__ import annotations

import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from field_helpers import SHORT_ROW, pruned_entries

from vinum_bt.mission.ledger import Ledger
from vinum_bt.types import VineStatus

pytestmark = pytest.mark.slow  # missions killed and resumed

ROOT = Path(__file__).resolve().parents[1]


def _vinum(tmp_path: Path, ledger: Path, resume: bool) -> subprocess.Popen:
    mode = "--resume" if resume else "--ledger"
    cmd = [sys.executable, "-m", "vinum_bt", "run", "--scenario", str(SHORT_ROW), "--view", "none", "--out", str(tmp_path / "out"), mode, str(ledger)]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(ROOT)})


def _runs_journalled(ledger: Path) -> int:
    """How many runs have written to the ledger's journal so far (read-only, beside the writer)."""
    if not ledger.exists():
        return 0
    db = sqlite3.connect(f"file:{ledger}?mode=ro", uri=True, timeout=5.0)
    try:
        return len(db.execute("SELECT DISTINCT run FROM history").fetchall())
    except sqlite3.OperationalError:  # the writer has not made the table yet
        return 0
    finally:
        db.close()


def _wait_for_run(proc: subprocess.Popen, ledger: Path, before: int, timeout: float = 60.0) -> None:
    """Until the mission has journalled its first entry (imports take a second idle, many on a loaded machine), or it has ended."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and _runs_journalled(ledger) <= before and time.monotonic() < deadline:
        time.sleep(0.05)


def test_killed_at_random_and_resumed_every_vine_is_pruned_exactly_once(tmp_path):
    ledger = tmp_path / "row.sqlite"
    rng = random.Random(8)
    kills = 0
    for _ in range(5):
        before = _runs_journalled(ledger)
        proc = _vinum(tmp_path, ledger, resume=ledger.exists())
        _wait_for_run(proc, ledger, before)
        time.sleep(rng.uniform(0.0, 2.0))  # then killed at a random moment of the mission
        if proc.poll() is not None:
            break
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        kills += 1
    assert kills >= 3
    final = _vinum(tmp_path, ledger, resume=ledger.exists())
    _, err = final.communicate(timeout=120)
    assert final.returncode == 0, err.decode()

    records = Ledger.read(ledger)
    assert len(records) == 4  # one record per vine: none lost, none duplicated
    assert all(r.status is VineStatus.PRUNED for r in records)
    reader = Ledger.open(ledger, resume=True)
    try:
        history = reader.history()
    finally:
        reader.close()
    assert pruned_entries(history) == {r.id: 1 for r in records}
    runs = {h["run"] for h in history}
    assert len(runs) >= kills + 1
    confirmed = [h["vine_id"] for h in history if h["kind"] == "confirmed"]
    assert sorted(confirmed) == sorted(r.id for r in records)  # each vine added once, across all runs
