"""Trial logs: the run's event stream written to a JSONL file, and read back for replay.

A trial log is a text file of JSON objects, one per line (docs/log-format.md):

* line 1 is the **header**, ``{"kind": "header", "format": "vinum-log",
  "format_version": 1, "tree": ..., "source": ..., "vinum_bt": ..., "started": ...}``
  plus whatever the caller adds (robot, scenario, params);
* every later line is one event exactly as :meth:`~vinum_bt.events.TreeEvent.to_dict`
  (and the ``TickEvent`` / ``MissionEvent`` equivalents) wrote it, in publish order.

:class:`JsonlRecorder` is an ordinary event-stream subscriber: give it to
``EventStream.subscribe`` and close it when the run ends. Lines are flushed as they
are written, so a run that is killed still leaves a log that replays up to its last
complete line. The log is a must-deliver record: a line that cannot be written
(disk full, read-only) raises :class:`~vinum_bt.errors.RecordError` naming the file
and the cause, and the run stops (``vinum run`` exits 3). :func:`read_log` turns a log back into ``(header, events)`` with
:func:`~vinum_bt.events.event_from_dict`; a damaged log is a
:class:`~vinum_bt.errors.VinumError` naming the file and line.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from vinum_bt import __version__
from vinum_bt.errors import Position, RecordError, VinumError
from vinum_bt.events import Event, TreeEvent, event_from_dict, jsonable

__all__ = ["LOG_FORMAT", "LOG_VERSION", "JsonlRecorder", "iter_log", "read_log"]

LOG_FORMAT = "vinum-log"
LOG_VERSION = 1


class JsonlRecorder:
    """Write every event of a run to ``path`` as JSONL, after one header line.

    ``header`` names the run (``tree``, ``source``, anything else JSON-able). The
    format, its version, the vinum_bt version and the start time are added; ``tree``
    and ``source`` default to those of the run's ``tree`` event. The header is written
    with the first event, so it can name the tree even when the caller did not.
    """

    def __init__(self, path: str | Path, header: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self._header: dict[str, Any] = {
            "vinum_bt": __version__,
            "started": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            **(header or {}),
            "kind": "header",  # these three always identify the file, whatever the caller gave
            "format": LOG_FORMAT,
            "format_version": LOG_VERSION,
        }
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file: IO[str] | None = self.path.open("w", encoding="utf-8", buffering=1)
        except OSError as exc:
            raise VinumError(
                f"cannot write the trial log: {exc.strerror or exc}",
                where=Position(str(self.path)),
                hint="choose a writable path for --log",
            ) from exc
        self._header_written = False
        self.count = 0

    def _write(self, obj: dict[str, Any]) -> None:
        assert self._file is not None
        try:
            self._file.write(json.dumps(obj, separators=(",", ":"), allow_nan=False) + "\n")
        except OSError as exc:
            raise RecordError("the trial log", str(self.path), exc) from exc

    def _write_header(self, first: Event | None) -> None:
        if isinstance(first, TreeEvent):
            self._header.setdefault("tree", first.tree_name)
            self._header.setdefault("source", first.source)
        self._header.setdefault("tree", "")
        self._header.setdefault("source", "")
        self._write(jsonable(self._header))
        self._header_written = True

    def __call__(self, event: Event) -> None:
        """Append one event (subscriber interface)."""
        if self._file is None:
            return
        if not self._header_written:
            self._write_header(event)
        self._write(event.to_dict())
        self.count += 1

    def close(self) -> None:
        """Finish the file (a run with no events still gets its header)."""
        if self._file is None:
            return
        try:
            if not self._header_written:
                self._write_header(None)
        finally:
            file, self._file = self._file, None
            try:
                file.close()
            except OSError as exc:
                raise RecordError("the trial log", str(self.path), exc) from exc


def _bad(path: Path, line: int, message: str, hint: str) -> VinumError:
    return VinumError(message, where=Position(str(path), line, 1), hint=hint)


def iter_log(path: str | Path) -> tuple[dict[str, Any], Iterator[Event]]:
    """The header of the log at ``path`` and an iterator over its events, read lazily."""
    path = Path(path)
    try:
        handle = path.open("r", encoding="utf-8")
    except OSError as exc:
        raise VinumError(
            f"cannot read the trial log: {exc.strerror or exc}",
            where=Position(str(path)),
            hint="give the file written by `vinum run --log FILE`",
        ) from exc
    first = _read_line(handle, path, 1)
    if not first.strip():
        handle.close()
        raise _bad(path, 1, "the trial log is empty", "the run wrote nothing; record again with --log")
    header = _parse_line(path, 1, first)
    if header.get("kind") != "header" or header.get("format") != LOG_FORMAT:
        handle.close()
        raise _bad(path, 1, "not a vinum trial log (no vinum-log header on line 1)", "give a file written by --log")
    version = header.get("format_version")
    if not isinstance(version, int) or version > LOG_VERSION:
        handle.close()
        raise _bad(
            path,
            1,
            f"trial log format version {version!r} is not one this vinum_bt reads (up to {LOG_VERSION})",
            "upgrade vinum_bt to replay this log",
        )

    def events() -> Iterator[Event]:
        with handle:
            number = 1
            while text := _read_line(handle, path, number := number + 1):
                if not text.strip():
                    continue
                obj = _parse_line(path, number, text)
                try:
                    yield event_from_dict(obj)
                except (KeyError, TypeError, ValueError) as exc:
                    detail = f"missing field {exc}" if isinstance(exc, KeyError) else str(exc)
                    raise _bad(path, number, f"bad event: {detail}", "the log was edited or written by another program") from None

    return header, events()


MAX_LINE_CHARS = 8 * 1024 * 1024
"""The longest line a trial log may hold (a tick line is a few kilobytes)."""


def _read_line(handle: Any, path: Path, number: int) -> str:
    """Line ``number`` of the log ('' at the end); not UTF-8 text or far too long is a VinumError."""
    try:
        text = handle.readline(MAX_LINE_CHARS + 1)
    except UnicodeDecodeError:
        handle.close()
        raise _bad(path, number, "not a vinum trial log: the file is not UTF-8 text", "give the .jsonl file written by `vinum run --log FILE`") from None
    if len(text) > MAX_LINE_CHARS:
        handle.close()
        raise _bad(path, number, f"line longer than {MAX_LINE_CHARS // (1024 * 1024)} MB: not a line vinum writes", "the log was edited or written by another program")
    return text


def _parse_line(path: Path, number: int, text: str) -> dict[str, Any]:
    try:
        obj = json.loads(text)
    except RecursionError:
        raise _bad(path, number, "a JSON value nested too deeply", "the log was edited or written by another program") from None
    except json.JSONDecodeError as exc:
        cut = "" if text.endswith("\n") else " (the line is cut short: the run stopped while writing)"
        raise VinumError(
            f"not valid JSON: {exc.msg}{cut}",
            where=Position(str(path), number, exc.pos + 1),
            hint="delete the damaged line to replay the rest",
        ) from None
    if not isinstance(obj, dict):
        raise _bad(path, number, "each line must be a JSON object", "the log was edited or written by another program")
    return obj


def read_log(path: str | Path) -> tuple[dict[str, Any], list[Event]]:
    """Read a whole trial log: its header and every event, in order."""
    header, events = iter_log(path)
    return header, list(events)
