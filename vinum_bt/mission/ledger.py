"""The per-vine ledger: what was done to every vine, safe against crashes.

One SQLite file (WAL mode, ``synchronous=FULL``) holds

``vines``
    one row per vine: stable id, map position, status (pending, reached, pruned,
    skipped, failed, or suspected_missing: expected by the row's spacing, never found), reason,
    the errors where known -- ``arrival_error_m`` and ``heading_error_rad`` the ground
    truth a simulator scores (the paper's measure), ``goal_error_m`` the robot's own
    estimate of how far from its goal it stopped -- attempts, times, and which tree and
    robot profile handled it;
``history``
    an append-only journal of every change and every operator decision, in order.

Every change is committed *before* :meth:`Ledger.record` returns, so the mission acts
only on what is already on disk: a process killed at any instant loses nothing it
has acted on. Two rules make a resumed row safe:

* a vine is handed to the arm only after ``prune_started`` is committed; a vine found
  with an unfinished pruning cycle on resume (killed mid-cycle) is offered to the arm
  again to *finish* that cycle, and completion is recorded once, so the journal holds
  exactly one ``pruned`` entry per vine;
* vines seen in an earlier run are re-associated with new detections by position
  (:meth:`Ledger.associate`), so a vine already pruned is never approached again even
  though the new run's clustering filter numbers tracks afresh.

A ledger knows its row: ``meta`` records the format, the tree, the robot profile and
the row (the operator's ``--row`` id, or the simulated scenario). ``--resume`` checks
the file *read-only* before anything is written: a SQLite file with vinum's three
tables and format marker, ``PRAGMA integrity_check`` ok, every status known and every
coordinate a finite number, writable, and of the same tree, profile and row (another
row's ledger only with ``force=True``, ``--force-resume``). A refused file is left
byte-for-byte as it was.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import sqlite3
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vinum_bt.errors import Position, RecordError, VinumError
from vinum_bt.events import Arrived, Scored, VineConfirmed
from vinum_bt.geometry.georef import Georeference
from vinum_bt.types import FINAL, VineRecord, VineStatus

__all__ = ["Ledger", "RowLedger"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS vines (
    id INTEGER PRIMARY KEY,
    x REAL NOT NULL, y REAL NOT NULL,
    status TEXT NOT NULL, reason TEXT NOT NULL DEFAULT '',
    arrival_error_m REAL, heading_error_rad REAL, goal_error_m REAL,
    attempts INTEGER NOT NULL DEFAULT 0,
    prune_open INTEGER NOT NULL DEFAULT 0,
    first_seen REAL NOT NULL, updated REAL NOT NULL,
    tree TEXT NOT NULL DEFAULT '', profile TEXT NOT NULL DEFAULT ''
);
CREATE TABLE IF NOT EXISTS history (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    wall REAL NOT NULL, t REAL NOT NULL, run INTEGER NOT NULL,
    vine_id INTEGER, kind TEXT NOT NULL, detail TEXT NOT NULL
);
"""

_COLUMNS = "id, x, y, status, reason, arrival_error_m, heading_error_rad, attempts, prune_open, first_seen, updated, goal_error_m"
_FORMAT = "vinum-ledger/1"
_IDENTITY = ("tree", "profile", "row")
_SQLITE_MAGIC = b"SQLite format 3\x00"
_TABLES = {
    "meta": {"key", "value"},
    "vines": set(_COLUMNS.replace(" ", "").split(",")) - {"goal_error_m"} | {"tree", "profile"},
    "history": {"seq", "wall", "t", "run", "vine_id", "kind", "detail"},
}
_ADDED = {"goal_error_m": "REAL"}  # vines columns added after format 1: added on open, NULL when read from an older file


def _missing_columns(db: sqlite3.Connection) -> list[str]:
    """The :data:`_ADDED` columns the file's vines table lacks."""
    have = {row[1] for row in db.execute("PRAGMA table_info(vines)")}
    return [name for name in _ADDED if name not in have]


class Ledger:
    """A crash-safe record of every vine of a row (see the module docstring)."""

    def __init__(self, connection: sqlite3.Connection, path: Path, tree: str, profile: str, run: int, row: str = "") -> None:
        self._db = connection
        self.path = path
        self.tree = tree
        self.profile = profile
        self.row = row
        self.run = run

    @classmethod
    def open(
        cls,
        path: str | Path,
        *,
        tree: str = "",
        profile: str = "",
        row: str | None = None,
        resume: bool = False,
        force: bool = False,
        timeout: float = 2.0,
        georeference: dict[str, float] | None = None,
    ) -> Ledger:
        """Open (resume) or create a ledger file; a file that is not this row's ledger is a VinumError.

        ``tree``, ``profile`` and ``row`` are recorded in a new ledger and, on resume,
        must match what the ledger recorded (``row=None`` and empty names are not
        compared; ``force`` resumes another row's ledger, journalling that it did).

        ``georeference`` (latitude, longitude, heading_deg of the map frame, from the
        vineyard's config) is kept in the file, so exports can give WGS84 coordinates.
        ``timeout`` is how long (seconds) a write waits for another process's lock on the
        file before it fails (a :class:`~vinum_bt.errors.RecordError`).
        """
        p = Path(path)
        identity = {"tree": tree, "profile": profile, "row": row}
        adopted = cls.check(p, tree=tree, profile=profile, row=row, resume=resume, force=force)
        try:
            if not resume:
                _create(p, {k: identity[k] or "" for k in _IDENTITY})
            db = sqlite3.connect(str(p), isolation_level=None, timeout=timeout)
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=FULL")
            for name in _missing_columns(db):
                db.execute(f"ALTER TABLE vines ADD COLUMN {name} {_ADDED[name]}")
            run = int(db.execute("SELECT COUNT(*) FROM history WHERE kind='run_started'").fetchone()[0]) + 1
        except sqlite3.DatabaseError as exc:
            raise VinumError(f"cannot open the ledger {p}: {exc}", where=Position(str(p)), hint="check the file and its folder are writable") from None
        ledger = cls(db, p, tree, profile, run, row or "")
        detail: dict[str, Any] = {"tree": tree, "profile": profile, "row": row or "", "resume": resume}
        if adopted:
            detail["forced"] = adopted
        if georeference is not None:
            with ledger._transaction():
                db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('georeference', ?)", (json.dumps(georeference),))
        ledger._journal(None, "run_started", detail, 0.0)
        return ledger

    @staticmethod
    def read_georeference(path: str | Path) -> dict[str, float] | None:
        """The georeference a ledger file keeps, or None (its map frame is local)."""
        meta = _check_ledger(Path(path), writable=False)
        return json.loads(meta["georeference"]) if "georeference" in meta else None

    @classmethod
    def check(cls, path: str | Path, *, tree: str = "", profile: str = "", row: str | None = None, resume: bool = False, force: bool = False) -> dict[str, Any]:
        """What :meth:`open` checks, without writing anything: raise a VinumError, or
        return the identity fields ``force`` overrides (``{}`` when it is this row's)."""
        p = Path(path)
        if resume and not p.is_file():
            raise VinumError(f"no ledger to resume at {p}", where=Position(str(p)), hint="start with --ledger FILE first")
        if not resume:
            if p.exists() or p.is_symlink():
                raise VinumError(f"ledger {p} already exists", where=Position(str(p)), hint="use --resume to continue it, or choose a new file")
            return {}
        recorded = _check_ledger(p, writable=True)
        identity = {"tree": tree, "profile": profile, "row": row}
        mismatched = {k: (recorded.get(k, ""), v) for k, v in identity.items() if v is not None and (v or k == "row") and recorded.get(k, "") != v}
        if mismatched and not force:
            what = "; ".join(f"{k} {old or '(none)'!r} where this run has {new or '(none)'!r}" for k, (old, new) in mismatched.items())
            raise VinumError(
                f"{p} is the ledger of another row: it records {what}",
                where=Position(str(p)),
                hint="resume it with the tree, --profile, --scenario and --row it was written with, or pass --force-resume to continue it anyway",
            )
        return {k: {"ledger": old, "run": new} for k, (old, new) in mismatched.items()}

    @classmethod
    def read(cls, path: str | Path) -> list[VineRecord]:
        """The records of a ledger file, read-only (for ``vinum ledger``)."""
        p = Path(path)
        if not p.is_file():
            raise VinumError(f"ledger not found: {p}", where=Position(str(p)), hint="check the path")
        _check_ledger(p, writable=False)
        with contextlib.closing(_read_only(p)) as db:
            missing = _missing_columns(db)
            columns = ", ".join("NULL" if c.strip() in missing else c.strip() for c in _COLUMNS.split(","))
            return [_record(row) for row in db.execute(f"SELECT {columns} FROM vines ORDER BY id")]

    def close(self) -> None:
        """Close the file (everything is already committed)."""
        self._db.close()

    # --- reading ---------------------------------------------------------------

    def records(self) -> list[VineRecord]:
        """Every vine, by id."""
        return [_record(r) for r in self._db.execute(f"SELECT {_COLUMNS} FROM vines ORDER BY id")]

    def get(self, vine_id: int) -> VineRecord | None:
        """The record of ``vine_id`` or None."""
        row = self._db.execute(f"SELECT {_COLUMNS} FROM vines WHERE id=?", (vine_id,)).fetchone()
        return _record(row) if row else None

    def associate(self, x: float, y: float, radius: float) -> VineRecord | None:
        """The recorded vine nearest to ``(x, y)`` within ``radius`` metres, if any."""
        rows = self._db.execute(
            f"SELECT {_COLUMNS} FROM vines WHERE x BETWEEN ? AND ? AND y BETWEEN ? AND ?",
            (x - radius, x + radius, y - radius, y + radius),
        ).fetchall()
        best = min(rows, key=lambda r: math.hypot(r[1] - x, r[2] - y), default=None)
        if best is None or math.hypot(best[1] - x, best[2] - y) > radius:
            return None
        return _record(best)

    def history(self, vine_id: int | None = None) -> list[dict[str, Any]]:
        """The journal (optionally of one vine), oldest first."""
        query = "SELECT seq, wall, t, run, vine_id, kind, detail FROM history"
        rows = self._db.execute(query + (" WHERE vine_id=? ORDER BY seq" if vine_id is not None else " ORDER BY seq"), (() if vine_id is None else (vine_id,))).fetchall()
        return [{"seq": s, "wall": w, "t": t, "run": r, "vine_id": v, "kind": k, **json.loads(d)} for s, w, t, r, v, k, d in rows]

    # --- writing (each call is one committed transaction) -------------------------

    def add_vine(self, x: float, y: float, t: float, vine_id: int | None = None) -> VineRecord:
        """Record a newly confirmed vine (pending) and return it with its ledger id.

        The ledger id is ``vine_id`` (the mission's number of the vine) when no vine of
        the ledger has it yet, so a fresh ledger names every vine as the run does;
        otherwise (a resumed row's new vine) the next free id.
        """
        with self._transaction():
            taken = vine_id is None or self._db.execute("SELECT 1 FROM vines WHERE id=?", (vine_id,)).fetchone() is not None
            cur = self._db.execute(
                "INSERT INTO vines (id, x, y, status, first_seen, updated, tree, profile) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (None if taken else vine_id, x, y, VineStatus.PENDING.value, t, t, self.tree, self.profile),
            )
            if cur.lastrowid is None:
                raise sqlite3.DatabaseError("the new vine row got no id")
            vine_id = cur.lastrowid
            self._journal(vine_id, "confirmed", {"x": x, "y": y}, t, commit=False)
        return self.get(vine_id)  # type: ignore[return-value]

    def update_position(self, vine_id: int, x: float, y: float, t: float) -> None:
        """Refine a pending vine's position as more detections arrive."""
        with self._transaction():
            self._db.execute("UPDATE vines SET x=?, y=?, updated=? WHERE id=? AND status=?", (x, y, t, vine_id, VineStatus.PENDING.value))

    def prune_started(self, vine_id: int, t: float) -> None:
        """Write ahead of handing ``vine_id`` to the arm."""
        with self._transaction():
            self._db.execute("UPDATE vines SET prune_open=1, attempts=attempts+1, updated=? WHERE id=?", (t, vine_id))
            self._journal(vine_id, "prune_started", {}, t, commit=False)

    def record(
        self,
        vine_id: int,
        status: VineStatus,
        t: float,
        reason: str = "",
        arrival_error_m: float | None = None,
        heading_error_rad: float | None = None,
        goal_error_m: float | None = None,
    ) -> VineRecord:
        """Set a vine's status (and its errors where known); returns the committed record."""
        current = self.get(vine_id)
        if current is None:
            raise KeyError(f"vine {vine_id} is not in the ledger")
        if current.status is VineStatus.PRUNED and status is VineStatus.PRUNED:
            raise RuntimeError(f"vine {vine_id} is already pruned: refusing to record it twice")
        with self._transaction():
            self._db.execute(
                "UPDATE vines SET status=?, reason=?, arrival_error_m=COALESCE(?, arrival_error_m),"
                " heading_error_rad=COALESCE(?, heading_error_rad), goal_error_m=COALESCE(?, goal_error_m),"
                " prune_open=0, updated=?, tree=?, profile=? WHERE id=?",
                (status.value, reason, arrival_error_m, heading_error_rad, goal_error_m, t, self.tree, self.profile, vine_id),
            )
            detail: dict[str, Any] = {"status": status.value, "reason": reason}
            if arrival_error_m is not None:
                detail["arrival_error_m"] = arrival_error_m
            if goal_error_m is not None:
                detail["goal_error_m"] = goal_error_m
            self._journal(vine_id, "status", detail, t, commit=False)
        return self.get(vine_id)  # type: ignore[return-value]

    def decision(self, vine_id: int | None, who: str, decision: str, t: float, reason: str = "") -> None:
        """Journal an operator decision (pause, resume, confirm, skip, e-stop)."""
        self._journal(vine_id, "operator", {"who": who, "decision": decision, "reason": reason}, t)

    def prune_open(self, vine_id: int) -> bool:
        """True when a pruning cycle on ``vine_id`` was started but never recorded as done."""
        row = self._db.execute("SELECT prune_open FROM vines WHERE id=?", (vine_id,)).fetchone()
        return bool(row and row[0])

    # --- export ------------------------------------------------------------------

    @staticmethod
    def to_csv(records: list[VineRecord]) -> str:
        """The records as CSV text: one meaning per column, its unit in its name, rounded to what it means.

        Positions and errors to the millimetre, the heading error to a tenth of a degree,
        times to a tenth of a second; an empty cell is a value not known (the arrival and
        heading errors are the simulator's ground truth, absent on a real robot).
        """

        def mm(value: float | None) -> str:
            return "" if value is None else f"{value:.3f}"

        out = io.StringIO()
        writer = csv.writer(out)
        writer.writerow(["id", "x_m", "y_m", "status", "reason", "arrival_error_m", "heading_error_deg", "goal_error_m", "attempts", "first_seen_s", "updated_s"])
        for r in records:
            heading = "" if r.heading_error_rad is None else f"{math.degrees(r.heading_error_rad):.1f}"
            writer.writerow(
                [r.id, mm(r.x), mm(r.y), r.status.value, r.reason, mm(r.arrival_error_m), heading, mm(r.goal_error_m), r.attempts, f"{r.first_seen:.1f}", f"{r.updated:.1f}"]
            )
        return out.getvalue()

    @staticmethod
    def to_geojson(records: list[VineRecord], georeference: dict[str, float] | None = None) -> dict[str, Any]:
        """The records as a GeoJSON FeatureCollection of points.

        With a ``georeference`` the points are WGS84 longitude/latitude (GeoJSON's own
        frame); without one they are local map metres, which the collection says in its
        ``vinum_frame`` member (GeoJSON readers would otherwise take them for degrees).
        """
        if georeference is not None:
            to_wgs84 = Georeference.from_dict(georeference).to_wgs84
            frame = "WGS84 longitude, latitude (degrees)"
        else:

            def to_wgs84(x: float, y: float) -> tuple[float, float]:
                return (round(x, 3), round(y, 3))

            frame = "local map frame, metres (x, y): the vineyard config gives no georeference, so these are not longitude/latitude"
        features = []
        for r in records:
            lon, lat = to_wgs84(r.x, r.y)
            properties = {"id": r.id, "status": r.status.value, "reason": r.reason, "arrival_error_m": r.arrival_error_m, "goal_error_m": r.goal_error_m, "attempts": r.attempts}
            if georeference is not None:
                properties.update(x_m=round(r.x, 3), y_m=round(r.y, 3))
                lon, lat = round(lon, 8), round(lat, 8)  # about a millimetre
            features.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]}, "properties": properties})
        return {"type": "FeatureCollection", "vinum_frame": frame, "features": features}

    # --- internals ---------------------------------------------------------------

    def _transaction(self) -> _Transaction:
        return _Transaction(self._db)

    def _journal(self, vine_id: int | None, kind: str, detail: dict[str, Any], t: float, commit: bool = True) -> None:
        statement = "INSERT INTO history (wall, t, run, vine_id, kind, detail) VALUES (?, ?, ?, ?, ?, ?)"
        values = (time.time(), t, self.run, vine_id, kind, json.dumps(detail))
        if commit:
            with self._transaction():
                self._db.execute(statement, values)
        else:
            self._db.execute(statement, values)


class _Transaction:
    """``BEGIN IMMEDIATE`` ... ``COMMIT`` (``ROLLBACK`` on error) on an autocommit connection."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self._db = db

    def __enter__(self) -> None:
        self._db.execute("BEGIN IMMEDIATE")

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        if exc_type is None:
            self._db.execute("COMMIT")
        elif self._db.in_transaction:
            try:
                self._db.execute("ROLLBACK")
            except sqlite3.Error:
                pass  # the error being raised says more than the failed rollback


def _create(path: Path, identity: dict[str, str]) -> None:
    """Make a new ledger at ``path`` all at once: built beside it, then renamed into place,
    so a process killed while creating it leaves no half-made ledger behind."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".new")
    os.close(fd)
    temp = Path(name)
    try:
        with contextlib.closing(sqlite3.connect(name, isolation_level=None)) as db:
            db.execute("PRAGMA journal_mode=WAL")
            db.executescript(_SCHEMA)
            with _Transaction(db):
                db.executemany("INSERT INTO meta (key, value) VALUES (?, ?)", [("format", _FORMAT), *identity.items()])
        os.replace(temp, path)
    finally:
        for leftover in (temp, Path(name + "-wal"), Path(name + "-shm")):
            leftover.unlink(missing_ok=True)


def _read_only(path: Path) -> sqlite3.Connection:
    """A connection that cannot write ``path`` (a WAL left by a killed run is still read)."""
    return sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)


def _check_ledger(path: Path, *, writable: bool) -> dict[str, str]:
    """Check ``path`` is a sound vinum ledger without writing to it; return its ``meta``.

    Refused (a :class:`VinumError`): anything but a SQLite file, a database without
    vinum's tables and format marker, one failing ``PRAGMA integrity_check``, a vine
    with an unknown status or a coordinate that is not a finite number, and (when
    ``writable``) a file or folder this process cannot write.
    """
    where = Position(str(path))
    hint = "pass the .sqlite file written by --ledger"

    def refuse(why: str, fix: str = hint) -> VinumError:
        return VinumError(f"{path} is not a vinum ledger: {why}", where=where, hint=fix)

    try:
        with path.open("rb") as f:
            head = f.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise VinumError(f"cannot read the ledger {path}: {exc.strerror or exc}", where=where) from None
    if not head:
        raise refuse("the file is empty")
    if head != _SQLITE_MAGIC:
        raise refuse("not a SQLite database")
    try:
        with contextlib.closing(_read_only(path)) as db:
            found = {name for (name,) in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            missing = sorted(set(_TABLES) - found)
            if missing:
                raise refuse(f"it has no {', '.join(missing)} table", hint if len(missing) == len(_TABLES) else "the ledger is damaged: restore it from a backup")
            for table, columns in _TABLES.items():
                have = {row[1] for row in db.execute(f"PRAGMA table_info({table})")}
                if not columns <= have:
                    raise refuse(f"its {table} table lacks {', '.join(sorted(columns - have))}", "the ledger is damaged: restore it from a backup")
            meta = dict(db.execute("SELECT key, value FROM meta").fetchall())
            if meta.get("format") != _FORMAT:
                raise refuse(f"no vinum format marker (found {meta.get('format')!r})", "a ledger written by an older vinum cannot be resumed: start a new one with --ledger")
            check = [row[0] for row in db.execute("PRAGMA integrity_check")]
            if check != ["ok"]:
                raise VinumError(
                    f"the ledger {path} fails SQLite's integrity check: {check[0]}",
                    where=where,
                    hint="the file is damaged: restore it from a backup, or start a new one with --ledger",
                )
            statuses = ", ".join(f"'{s.value}'" for s in VineStatus)
            bad = db.execute(
                f"SELECT id, status, x, y FROM vines WHERE status NOT IN ({statuses}) OR typeof(x) NOT IN ('real', 'integer')"
                " OR typeof(y) NOT IN ('real', 'integer') OR abs(x) > 1e7 OR abs(y) > 1e7 OR x != x OR y != y LIMIT 1"
            ).fetchone()
            if bad is not None:
                vid, status, x, y = bad
                raise VinumError(
                    f"the ledger {path} is damaged: vine {vid} has status {str(status)[:40]!r} at ({str(x)[:20]}, {str(y)[:20]})",
                    where=where,
                    hint=f"a status is one of {', '.join(s.value for s in VineStatus)} and a position is two numbers in metres",
                )
    except sqlite3.DatabaseError as exc:
        raise refuse(str(exc)) from None
    if writable:
        for target in (path, path.parent):
            if not os.access(target, os.W_OK):
                raise VinumError(
                    f"cannot resume {path}: {'the file' if target == path else 'its folder'} is read-only",
                    where=where,
                    hint="make it writable (chmod u+w), or copy the ledger somewhere writable and resume the copy",
                )
    return meta


def _record(row: tuple) -> VineRecord:
    vid, x, y, status, reason, err, herr, attempts, _open, first, updated, goal = row
    return VineRecord(
        id=vid,
        x=x,
        y=y,
        status=VineStatus(status),
        reason=reason,
        arrival_error_m=err,
        heading_error_rad=herr,
        goal_error_m=goal,
        attempts=attempts,
        first_seen=first,
        updated=updated,
    )


class RowLedger:
    """The link between one run's vine tracks and the ledger's vines (``services["ledger"]``).

    The clustering filter numbers its tracks afresh in every run, the ledger keeps its own
    ids, so this object maps each track id to a ledger id: a track is *claimed* the first
    time the mission confirms or selects it, by :meth:`Ledger.associate` within
    ``radius`` metres of a vine already recorded (a resumed row), else as a new vine.
    It also remembers the newest arrival error of each track from the event stream
    (``arrived``: the robot's own goal error, known on every robot; then ``scored``, sent
    by the simulator when the arm starts: the true arm-base error) so the status
    records carry the best error known at the time.

    The resume rule: a vine whose ledger status is final (:data:`FINAL`: pruned, skipped
    or failed, by the mission or by the operator) is never visited again; a vine left
    pending or reached, even with a pruning cycle started and never finished (the
    process was killed mid-cycle), is visited again and its cycle run to the end once,
    so the journal holds at most one ``pruned`` entry per vine.

    The ledger is a must-deliver record: every method raises
    :class:`~vinum_bt.errors.RecordError` (naming the file and the cause) when the file
    cannot be read or written (disk full, read-only, locked by another process);
    the runner then holds the robot and stops the mission.
    """

    def __init__(self, ledger: Ledger, radius: float = 0.35) -> None:
        if radius <= 0:
            raise ValueError("the association radius must be positive")
        self.ledger = ledger
        self.radius = radius
        self._ids: dict[int, int] = {}
        self._truth: dict[int, tuple[float | None, float | None]] = {}  # track -> the simulator's (arrival error, heading error)
        self._goal_error: dict[int, float] = {}  # track -> the robot's own distance from its goal at arrival

    @contextlib.contextmanager
    def _writing(self) -> Iterator[None]:
        try:
            yield
        except (sqlite3.Error, OSError) as exc:
            raise RecordError("the ledger", str(self.ledger.path), exc) from exc

    def claim(self, track_id: int, x: float, y: float, t: float) -> VineRecord:
        """The ledger record of track ``track_id`` at ``(x, y)``: linked, re-associated or added."""
        with self._writing():
            return self._claim(track_id, x, y, t)

    def _claim(self, track_id: int, x: float, y: float, t: float) -> VineRecord:
        vine_id = self._ids.get(track_id)
        if vine_id is not None:
            record = self.ledger.get(vine_id)
            if record is not None and record.status is VineStatus.PENDING:
                self.ledger.update_position(vine_id, x, y, t)
            return self.ledger.get(vine_id)  # type: ignore[return-value]
        record = self.ledger.associate(x, y, self.radius) or self.ledger.add_vine(x, y, t, vine_id=track_id)
        self._ids[track_id] = record.id
        return record

    def ledger_id(self, track_id: int) -> int | None:
        """The ledger id a track was claimed as, if it was."""
        return self._ids.get(track_id)

    def record(self, track_id: int, x: float, y: float, status: VineStatus, t: float, reason: str = "") -> VineRecord:
        """Commit ``status`` for the track's vine, with the arrival error known for it."""
        with self._writing():
            vine_id = self._claim(track_id, x, y, t).id
            error, heading = self._truth.get(track_id, (None, None))
            return self.ledger.record(vine_id, status, t, reason, arrival_error_m=error, heading_error_rad=heading, goal_error_m=self._goal_error.get(track_id))

    def suspected_missing(self, x: float, y: float, t: float, reason: str) -> VineRecord:
        """Record a vine expected at ``(x, y)`` and not found (not final: a resumed row looks again)."""
        record = self.ledger.associate(x, y, self.radius) or self.ledger.add_vine(x, y, t)
        if record.status in FINAL:
            return record
        return self.ledger.record(record.id, VineStatus.MISSING, t, reason)

    def prune_started(self, track_id: int, x: float, y: float, t: float) -> None:
        """Commit the start of a pruning cycle (before the arm is asked)."""
        with self._writing():
            self.ledger.prune_started(self._claim(track_id, x, y, t).id, t)

    def prune_open(self, track_id: int) -> bool:
        """True when the track's vine has a pruning cycle started and never recorded as done."""
        vine_id = self._ids.get(track_id)
        with self._writing():
            return vine_id is not None and self.ledger.prune_open(vine_id)

    def decision(self, track_id: int | None, who: str, decision: str, t: float, reason: str = "") -> None:
        """Journal an operator decision (about a track's vine, or the mission when None)."""
        with self._writing():
            self.ledger.decision(None if track_id is None else self._ids.get(track_id), who, decision, t, reason)

    def __call__(self, event: Any) -> None:
        """Event-stream subscriber: claim confirmed vines, remember arrival errors."""
        if isinstance(event, VineConfirmed):
            self.claim(int(event.vine_id), float(event.x), float(event.y), event.t)
        elif isinstance(event, Arrived) and event.vine_id is not None and event.position_error is not None:
            self._goal_error[int(event.vine_id)] = float(event.position_error)
        elif isinstance(event, Scored):
            self._truth[int(event.requested_id)] = (event.error_m, event.heading_error_rad)
