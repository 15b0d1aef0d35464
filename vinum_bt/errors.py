"""The project's one error type, and the positioned diagnostics it carries.

Every user error (a bad tree file, a bad profile, a bad CLI value, a corrupt bag)
becomes a :class:`VinumError` holding one or more :class:`Diagnostic` lines of the
form ``path:line:col: message (hint: ...)``. The CLI prints them, exits with code 2
and never shows a traceback. Code that finds several problems in one file collects
them all before raising, so a user fixes a file in one go.

:class:`RecordError` is the other kind: a record the mission must keep (the ledger,
the trial log, the MCAP recording) could not be written. The run holds the robot,
stops, and ``vinum run`` exits with :data:`RECORD_EXIT_CODE` (3).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

__all__ = ["Diagnostic", "VinumError", "Position", "RecordError", "RECORD_EXIT_CODE", "closest", "closest_name", "describe_os_error"]

RECORD_EXIT_CODE = 3
"""``vinum run``'s exit code when a must-deliver record failed and the mission was stopped."""


@dataclass(frozen=True)
class Position:
    """Where something is in a file: 1-based line and column (0 when unknown)."""

    path: str
    line: int = 0
    col: int = 0

    def __str__(self) -> str:
        if self.line:
            return f"{self.path}:{self.line}:{self.col}"
        return self.path


@dataclass(frozen=True)
class Diagnostic:
    """One problem found in user input, with where it is and how to fix it."""

    where: Position
    message: str
    hint: str = ""
    severity: str = "error"

    def format(self) -> str:
        """``path:line:col: error: message (hint: ...)``, always one line."""
        text = f"{self.where}: {self.severity}: {self.message}"
        text = f"{text} (hint: {self.hint})" if self.hint else text
        return " ".join(text.splitlines())


class VinumError(Exception):
    """A user error: bad input that the user can fix. Carries its diagnostics."""

    def __init__(self, diagnostics: Iterable[Diagnostic] | str, *, where: Position | None = None, hint: str = ""):
        if isinstance(diagnostics, str):
            diagnostics = [Diagnostic(where or Position("vinum"), diagnostics, hint)]
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        super().__init__("\n".join(d.format() for d in self.diagnostics))


class RecordError(Exception):
    """A must-deliver record could not be written: ``what`` (e.g. "the ledger") at ``path``, and why."""

    def __init__(self, what: str, path: str, cause: BaseException | str) -> None:
        self.what = what
        self.path = str(path)
        self.cause = cause if isinstance(cause, str) else describe_os_error(cause)
        super().__init__(f"cannot write {what} {self.path}: {self.cause}")


def describe_os_error(exc: BaseException) -> str:
    """A short cause for an I/O error: ``No space left on device (ENOSPC)``, a database error's text."""
    import errno as _errno

    code = getattr(exc, "errno", None)
    strerror = getattr(exc, "strerror", None)
    if isinstance(code, int) and strerror:
        name = _errno.errorcode.get(code)
        return f"{strerror} ({name})" if name else str(strerror)
    return str(exc) or type(exc).__name__


def closest_name(name: str, candidates: Iterable[str]) -> str:
    """The one of ``candidates`` that ``name`` is most likely a misspelling of, or ''."""
    import difflib

    pool = list(candidates)
    matches = difflib.get_close_matches(name, pool, n=1, cutoff=0.6)
    if not matches:
        lowered = {c.lower(): c for c in pool}
        matches = [lowered[name.lower()]] if name.lower() in lowered else []
    return matches[0] if matches else ""


def closest(name: str, candidates: Iterable[str]) -> str:
    """A 'did you mean' hint for ``name`` among ``candidates``, or '' when nothing is close."""
    match = closest_name(name, candidates)
    return f"did you mean '{match}'?" if match else ""
