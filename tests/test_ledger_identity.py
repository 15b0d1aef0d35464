"""A ledger knows its row: --resume refuses another row's ledger, anything that is not a
sound vinum ledger, and a read-only one, before the simulator is built, and never writes
to a file it refuses (byte for byte unchanged)."""

from __future__ import annotations

import os
import sqlite3
from pathlib import Path

import pytest

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.mission.ledger import Ledger
from vinum_bt.types import VineStatus


def _ledger(path: Path, **identity: str) -> Path:
    ids = {"tree": "vineyard_row", "profile": "hyqreal", "row": "scenario default_row", **identity}
    ledger = Ledger.open(path, **ids)
    v = ledger.add_vine(1.0, 0.5, t=1.0)
    ledger.record(v.id, VineStatus.PRUNED, t=2.0)
    ledger.close()
    return path


def _resume(path: Path, tmp_path: Path, capsys, *extra: str) -> tuple[int, str]:
    code = main(["run", "--resume", str(path), "--view", "none", "--out", str(tmp_path / "out"), "--max-time", "1", *extra])
    return code, capsys.readouterr().err


def _refused_unchanged(path: Path, tmp_path: Path, capsys, needle: str, *extra: str) -> str:
    before = path.read_bytes()
    code, err = _resume(path, tmp_path, capsys, *extra)
    assert code == 2, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err
    assert path.read_bytes() == before
    assert not (tmp_path / "out" / "report.html").exists()
    return lines[0]


def test_a_ledger_of_another_profile_or_row_is_refused_and_says_how_to_force(tmp_path: Path, capsys) -> None:
    path = _ledger(tmp_path / "row.sqlite")
    line = _refused_unchanged(path, tmp_path, capsys, "is the ledger of another row", "--profile", "aliengo")
    assert "profile 'hyqreal' where this run has 'aliengo'" in line and "--force-resume" in line
    line = _refused_unchanged(path, tmp_path, capsys, "is the ledger of another row", "--row", "B12")
    assert "row 'scenario default_row' where this run has 'B12'" in line


def test_force_resume_continues_another_rows_ledger_and_journals_it(tmp_path: Path) -> None:
    path = _ledger(tmp_path / "row.sqlite", row="A3")
    with pytest.raises(VinumError, match="another row"):
        Ledger.open(path, tree="vineyard_row", profile="hyqreal", row="A4", resume=True)
    ledger = Ledger.open(path, tree="vineyard_row", profile="hyqreal", row="A4", resume=True, force=True)
    started = [h for h in ledger.history() if h["kind"] == "run_started"]
    assert started[-1]["forced"] == {"row": {"ledger": "A3", "run": "A4"}}
    ledger.close()


def test_an_unrelated_sqlite_database_is_refused_untouched(tmp_path: Path, capsys) -> None:
    path = tmp_path / "notes.sqlite"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE notes (body TEXT)")
    db.commit()
    db.close()
    _refused_unchanged(path, tmp_path, capsys, "is not a vinum ledger: it has no")
    assert {r[0] for r in sqlite3.connect(path).execute("SELECT name FROM sqlite_master")} == {"notes"}


def test_an_empty_file_is_not_a_ledger(tmp_path: Path, capsys) -> None:
    path = tmp_path / "empty.sqlite"
    path.touch()
    _refused_unchanged(path, tmp_path, capsys, "the file is empty")
    assert path.stat().st_size == 0


def test_a_ledger_missing_its_journal_is_refused_not_recreated(tmp_path: Path, capsys) -> None:
    path = _ledger(tmp_path / "row.sqlite")
    db = sqlite3.connect(path)
    db.execute("DROP TABLE history")
    db.commit()
    db.close()
    _refused_unchanged(path, tmp_path, capsys, "it has no history table")


def test_a_ledger_failing_the_integrity_check_is_refused(tmp_path: Path, capsys) -> None:
    path = _ledger(tmp_path / "row.sqlite")
    db = sqlite3.connect(path)
    db.execute("CREATE INDEX by_x ON vines(x)")
    db.commit()
    root = db.execute("SELECT rootpage FROM sqlite_master WHERE name='by_x'").fetchone()[0]
    page = db.execute("PRAGMA page_size").fetchone()[0]
    db.close()
    data = bytearray(path.read_bytes())
    data[root * page - 1] ^= 0x01  # one bit of the index's last cell: the index no longer matches its table
    path.write_bytes(bytes(data))
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA integrity_check").fetchone()[0] != "ok"
    _refused_unchanged(path, tmp_path, capsys, "fails SQLite's integrity check")


@pytest.mark.parametrize("update, needle", [("status='eaten'", "status 'eaten'"), ("x='left'", "at (left, ")])
def test_bad_rows_are_a_clean_error_for_ledger_and_resume(update: str, needle: str, tmp_path: Path, capsys) -> None:
    path = _ledger(tmp_path / "row.sqlite")
    db = sqlite3.connect(path)
    db.execute(f"UPDATE vines SET {update}")
    db.commit()
    db.close()
    _refused_unchanged(path, tmp_path, capsys, needle)
    for extra in ([], ["--csv"], ["--geojson"]):
        assert main(["ledger", str(path), *extra]) == 2
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write a read-only file")
def test_a_read_only_ledger_is_a_clean_error(tmp_path: Path, capsys) -> None:
    path = _ledger(tmp_path / "row.sqlite")
    path.chmod(0o444)
    _refused_unchanged(path, tmp_path, capsys, "is read-only")


def test_bad_output_paths_are_refused_before_the_mission(tmp_path: Path, capsys) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for argv, needle in (
        (["--out", str(a_file)], "is a file, not a folder"),
        (["--out", str(a_file / "sub")], "cannot write to --out"),
        (["--log", str(tmp_path)], "--log"),
        (["--record", str(a_file / "x.mcap")], "--record"),
    ):
        args = ["run", "--view", "none", "--max-time", "1", *argv]
        if "--out" not in argv:
            args += ["--out", str(tmp_path / "out")]
        assert main(args) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err
