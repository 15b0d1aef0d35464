"""The per-vine ledger: committed before acting, re-association on resume, exports, bad files."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import sqlite3

import pytest

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.mission.ledger import Ledger
from vinum_bt.types import VineStatus


def test_records_survive_reopen_and_history_is_ordered(tmp_path) -> None:
    path = tmp_path / "row.sqlite"
    ledger = Ledger.open(path, tree="vineyard_row", profile="hyqreal")
    a = ledger.add_vine(1.0, 2.0, t=0.5)
    b = ledger.add_vine(1.8, 2.0, t=0.6)
    ledger.prune_started(a.id, t=3.0)
    ledger.record(a.id, VineStatus.PRUNED, t=6.0, arrival_error_m=0.021)
    ledger.record(b.id, VineStatus.SKIPPED, t=9.0, reason="unreachable after 3 tries")
    ledger.close()

    again = Ledger.open(path, resume=True)
    by_id = {r.id: r for r in again.records()}
    assert by_id[a.id].status is VineStatus.PRUNED and by_id[a.id].arrival_error_m == pytest.approx(0.021)
    assert by_id[a.id].attempts == 1
    assert by_id[b.id].status is VineStatus.SKIPPED and by_id[b.id].reason == "unreachable after 3 tries"
    kinds = [h["kind"] for h in again.history()]
    assert kinds == ["run_started", "confirmed", "confirmed", "prune_started", "status", "status", "run_started"]
    assert again.run == 2


def test_a_vine_is_never_recorded_pruned_twice(tmp_path) -> None:
    ledger = Ledger.open(tmp_path / "l.sqlite")
    v = ledger.add_vine(0.0, 0.0, t=0.0)
    ledger.record(v.id, VineStatus.PRUNED, t=1.0)
    with pytest.raises(RuntimeError, match="already pruned"):
        ledger.record(v.id, VineStatus.PRUNED, t=2.0)


def test_associate_finds_the_nearest_vine_within_radius(tmp_path) -> None:
    ledger = Ledger.open(tmp_path / "l.sqlite")
    near = ledger.add_vine(0.0, 0.0, t=0.0)
    ledger.add_vine(0.8, 0.0, t=0.0)
    assert ledger.associate(0.1, 0.05, radius=0.3).id == near.id
    assert ledger.associate(0.4, 0.5, radius=0.3) is None


def test_an_unfinished_pruning_cycle_is_visible_on_resume(tmp_path) -> None:
    path = tmp_path / "l.sqlite"
    ledger = Ledger.open(path)
    v = ledger.add_vine(0.0, 0.0, t=0.0)
    ledger.prune_started(v.id, t=1.0)
    ledger.close()
    again = Ledger.open(path, resume=True)
    assert again.prune_open(v.id)
    again.record(v.id, VineStatus.PRUNED, t=2.0)
    assert not again.prune_open(v.id)


def _writer(path: str, ready) -> None:  # runs in a child process that gets SIGKILLed
    ledger = Ledger.open(path)
    i = 0
    while True:
        ledger.add_vine(float(i), 0.0, t=float(i))
        i += 1
        if i == 20:
            ready.set()


def test_sigkill_loses_nothing_committed(tmp_path) -> None:
    path = tmp_path / "killed.sqlite"
    ready = multiprocessing.Event()
    child = multiprocessing.get_context("fork").Process(target=_writer, args=(str(path), ready))
    child.start()
    assert ready.wait(20)
    os.kill(child.pid, signal.SIGKILL)
    child.join()
    records = Ledger.read(path)
    ids = [r.id for r in records]
    assert len(records) >= 20 and ids == list(range(1, len(ids) + 1))
    # every confirmed vine has its journal entry: no record without its history, none duplicated
    history = [h for h in Ledger.open(path, resume=True).history() if h["kind"] == "confirmed"]
    assert [h["vine_id"] for h in history] == ids


def test_open_refuses_to_overwrite_or_resume_nothing(tmp_path) -> None:
    path = tmp_path / "l.sqlite"
    with pytest.raises(VinumError, match="no ledger to resume"):
        Ledger.open(path, resume=True)
    Ledger.open(path).close()
    with pytest.raises(VinumError, match="already exists"):
        Ledger.open(path)


def test_a_file_that_is_not_a_ledger_is_a_clear_error(tmp_path, capsys) -> None:
    bogus = tmp_path / "notes.sqlite"
    bogus.write_text("this is not sqlite")
    assert main(["ledger", str(bogus)]) == 2
    err = capsys.readouterr().err
    assert "is not a vinum ledger" in err and "Traceback" not in err


def test_cli_prints_and_exports(tmp_path, capsys) -> None:
    path = tmp_path / "l.sqlite"
    ledger = Ledger.open(path)
    v = ledger.add_vine(1.25, -0.5, t=0.0)
    ledger.record(v.id, VineStatus.PRUNED, t=5.0, arrival_error_m=0.03)
    ledger.close()
    assert main(["ledger", str(path)]) == 0
    out = capsys.readouterr().out
    assert "pruned" in out and "3.0" in out and "1 pruned" in out
    assert main(["ledger", str(path), "--csv"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("id,x,y,status") and lines[1].startswith("1,1.2500,-0.5000,pruned")
    assert main(["ledger", str(path), "--geojson"]) == 0
    geo = json.loads(capsys.readouterr().out)
    assert geo["features"][0]["geometry"]["coordinates"] == [1.25, -0.5]


def test_wal_mode_is_on(tmp_path) -> None:
    path = tmp_path / "l.sqlite"
    Ledger.open(path).close()
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"
