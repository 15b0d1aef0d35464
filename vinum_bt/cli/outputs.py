"""A run's output paths, checked before the mission starts, and where results go if writing fails late.

``vinum run`` writes the run folder (``--out``: score, plot, report, event log) and
the files ``--log``, ``--record`` and ``--ledger`` name. :func:`check_outputs` creates
the folders and proves each one writable *before* the simulator is built or the robot
moves, so a bad path is one line and exit 2, not a crash after the whole mission.
If writing still fails at the end (the disk filled up during the run),
:func:`fallback_folder` gives a fresh folder under the system's temporary directory
for the report, and the message names it.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from vinum_bt.errors import Diagnostic, Position, VinumError

__all__ = ["check_outputs", "fallback_folder"]


def _why(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _check_folder(folder: Path, flag: str) -> str:
    """Create ``folder`` and write a probe file in it; return why that failed ('' when fine)."""
    if folder.exists() and not folder.is_dir():
        return f"{flag} {folder} is a file, not a folder"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".vinum-write-check-"):
            pass
    except OSError as exc:
        return f"cannot write to {flag} {folder}: {_why(exc)}"
    return ""


def _check_file(path: Path, flag: str) -> str:
    """Check a file the run will create or replace; return why it cannot be written ('' when fine)."""
    if path.is_dir():
        return f"{flag} {path} is a folder; give a file name"
    problem = _check_folder(path.parent, f"{flag}'s folder")
    if problem:
        return problem
    if path.exists() and not os.access(path, os.W_OK):
        return f"{flag} {path} is read-only"
    return ""


def check_outputs(out_dir: Path, files: dict[str, Path | None]) -> None:
    """Create ``out_dir`` and the folders of ``files`` (flag -> path) and check all are writable.

    Raises one :class:`VinumError` with a line per path that cannot be written.
    """
    problems = []
    problem = _check_folder(out_dir, "--out")
    if problem:
        problems.append(Diagnostic(Position("--out"), problem, "choose a folder you can write, e.g. --out runs/today"))
    for flag, path in files.items():
        if path is None:
            continue
        problem = _check_file(path, flag)
        if problem:
            problems.append(Diagnostic(Position(flag), problem, f"choose a writable path for {flag}"))
    if problems:
        raise VinumError(problems)


def fallback_folder(tree_name: str) -> Path:
    """A new folder under the temporary directory for results that could not go where asked."""
    return Path(tempfile.mkdtemp(prefix=f"vinum-{tree_name}-"))
