"""The per-vine ledger: committed before acting, re-association on resume, exports, bad files."""

from __future__ import annotations

import json
import math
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
    # spawn, not fork: by now the process has native threads (BLAS, OpenCV), and Python 3.12 warns
    # (rightly) that forking it may deadlock the child
    ctx = multiprocessing.get_context("spawn")
    ready = ctx.Event()
    child = ctx.Process(target=_writer, args=(str(path), ready))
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
    assert lines[0] == "id,x_m,y_m,status,reason,arrival_error_m,heading_error_deg,goal_error_m,attempts,first_seen_s,updated_s"
    assert lines[1] == "1,1.250,-0.500,pruned,,0.030,,,0,0.0,5.0"
    assert main(["ledger", str(path), "--geojson"]) == 0
    captured = capsys.readouterr()
    geo = json.loads(captured.out)
    assert geo["features"][0]["geometry"]["coordinates"] == [1.25, -0.5]
    assert "local map frame, metres" in geo["vinum_frame"] and "not longitude/latitude" in captured.err


def test_wal_mode_is_on(tmp_path) -> None:
    path = tmp_path / "l.sqlite"
    Ledger.open(path).close()
    assert sqlite3.connect(path).execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_the_robots_own_goal_error_and_the_simulators_truth_are_separate_columns(tmp_path, capsys) -> None:
    path = tmp_path / "l.sqlite"
    ledger = Ledger.open(path)
    v = ledger.add_vine(0.0, 0.0, t=0.0)
    ledger.record(v.id, VineStatus.PRUNED, t=2.0, arrival_error_m=0.0412345, heading_error_rad=0.01, goal_error_m=0.0061)
    w = ledger.add_vine(1.0, 0.0, t=0.0)
    ledger.record(w.id, VineStatus.PRUNED, t=3.0, goal_error_m=0.0123)  # a real robot: no ground truth
    ledger.close()
    assert main(["ledger", str(path), "--csv"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[1:]
    assert rows[0].split(",")[5:8] == ["0.041", "0.6", "0.006"]
    assert rows[1].split(",")[5:8] == ["", "", "0.012"]


def test_geojson_is_wgs84_when_the_vineyard_is_georeferenced(tmp_path, capsys) -> None:
    path = tmp_path / "l.sqlite"
    # the map origin in a Langhe vineyard, x pointing east
    ledger = Ledger.open(path, georeference={"latitude": 44.7, "longitude": 8.0, "heading_deg": 90.0})
    ledger.add_vine(0.0, 0.0, t=0.0)
    ledger.add_vine(100.0, 0.0, t=0.0)  # 100 m east
    ledger.add_vine(0.0, 100.0, t=0.0)  # 100 m north
    ledger.close()
    assert main(["ledger", str(path), "--geojson"]) == 0
    captured = capsys.readouterr()
    geo = json.loads(captured.out)
    assert geo["vinum_frame"].startswith("WGS84") and captured.err == ""
    (lon0, lat0), (lon1, lat1), (lon2, lat2) = (f["geometry"]["coordinates"] for f in geo["features"])
    assert (lon0, lat0) == (8.0, 44.7)

    # 100 m on the ground, measured back with the haversine formula on the mean Earth radius
    def metres(a, b):
        (la1, lo1), (la2, lo2) = (map(math.radians, p) for p in (a, b))
        h = math.sin((la2 - la1) / 2) ** 2 + math.cos(la1) * math.cos(la2) * math.sin((lo2 - lo1) / 2) ** 2
        return 2 * 6371008.8 * math.asin(math.sqrt(h))

    assert lat1 == pytest.approx(44.7, abs=1e-7) and lon1 > 8.0
    assert lon2 == pytest.approx(8.0, abs=1e-7) and lat2 > 44.7
    assert metres((lat0, lon0), (lat1, lon1)) == pytest.approx(100.0, abs=0.5)
    assert metres((lat0, lon0), (lat2, lon2)) == pytest.approx(100.0, abs=0.5)
