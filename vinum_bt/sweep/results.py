"""The results of a sweep: one :class:`RunRow` per run, appended to ``results.jsonl`` as it arrives.

Only the sweep's driver writes the file, one JSON line per finished run, flushed and
fsynced before the run counts as done; so a killed driver (even SIGKILL) loses at
most the runs still in flight, and :meth:`ResultsFile.open` on resume drops a torn
last line and tells which combinations are done. A run that could not finish (the
worker raised, or it was lost more often than the retries allow) is a row too, with
outcome ``error`` or ``lost`` and the reason: a run is reported once, never dropped.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import IO, Any

from vinum_bt.errors import Position, VinumError

__all__ = ["RunRow", "ResultsFile", "error_stats", "FAILED_OUTCOMES", "MEASURE_FIELDS"]

FAILED_OUTCOMES = ("error", "lost")
"""Outcomes of runs that produced no mission result."""

MEASURE_FIELDS = (
    "key",
    "variant",
    "tree",
    "params",
    "varied",
    "scenario",
    "profile",
    "seed",
    "outcome",
    "exit_code",
    "total",
    "visited",
    "skipped",
    "false_vines",
    "suspected_missing",
    "errors_m",
    "residuals_m",
    "mean_m",
    "std_m",
    "p95_m",
    "max_m",
    "mission_time_s",
)
"""The fields a run's result is made of: equal for the same run on any executor (wall time, worker and attempt vary)."""


@dataclass
class RunRow:
    """One run's record: what ran, how it ended (as the run reports it), the paper's measure, and timings.

    Errors are metres; the stats are over the first-visit arrival errors of the run's
    true vines (None without any). ``exit_code`` is the mission's own (None when the
    run produced no result); ``attempts`` counts tries on the local executor (None on
    Ray, which retries lost workers itself).
    """

    key: str
    variant: str
    tree: str
    params: dict[str, Any]
    varied: dict[str, Any]
    scenario: str
    profile: str
    seed: int
    outcome: str
    exit_code: int | None = None
    total: int | None = None
    visited: int | None = None
    skipped: int | None = None
    false_vines: int | None = None
    suspected_missing: int | None = None
    errors_m: list[float] = field(default_factory=list)
    residuals_m: list[float] = field(default_factory=list)
    mean_m: float | None = None
    std_m: float | None = None
    p95_m: float | None = None
    max_m: float | None = None
    mission_time_s: float | None = None
    wall_s: float = 0.0
    attempts: int | None = None
    worker: str = ""
    error: str = ""

    @property
    def failed(self) -> bool:
        """True when the run produced no mission result."""
        return self.outcome in FAILED_OUTCOMES

    @property
    def label(self) -> str:
        """The variant and its varied values (``ours residual_tolerance=0.02``): what the summary groups by."""
        return " ".join([self.variant, *(f"{k}={_brief(v)}" for k, v in self.varied.items())])

    def measure(self) -> dict[str, Any]:
        """The fields that make the run's result (see :data:`MEASURE_FIELDS`)."""
        return {name: getattr(self, name) for name in MEASURE_FIELDS}

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True, allow_nan=False)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunRow:
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in known})


def _brief(value: Any) -> str:
    """A param value for a label: floats briefly (0.03, 1.73), others as YAML would write them."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def error_stats(errors_m: list[float]) -> dict[str, float | None]:
    """Mean, std, 95th percentile and max of a run's arrival errors (None without any)."""
    import numpy as np

    if not errors_m:
        return {"mean_m": None, "std_m": None, "p95_m": None, "max_m": None}
    e = np.asarray(errors_m, float)
    return {"mean_m": float(e.mean()), "std_m": float(e.std()), "p95_m": float(np.percentile(e, 95)), "max_m": float(e.max())}


class ResultsFile:
    """``results.jsonl`` of one output folder: the rows so far, and appending new ones durably."""

    NAME = "results.jsonl"

    def __init__(self, path: Path, rows: list[RunRow]) -> None:
        self.path = path
        self.rows = rows
        self._file: IO[str] | None = None

    @classmethod
    def open(cls, out_dir: str | Path, *, resume: bool, overwrite: bool = False) -> ResultsFile:
        """The folder's results file. Without ``resume`` it must hold no results yet, unless ``overwrite`` empties it."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        path = out / cls.NAME
        rows: list[RunRow] = []
        if path.exists() and overwrite and not resume:
            path.unlink()
        if path.exists():
            rows = cls._read(path)
            if rows and not resume:
                raise VinumError(
                    f"{path} already holds {len(rows)} results", where=Position(str(path)), hint="pass --resume to run only the missing combinations, or choose another --out"
                )
        return cls(path, rows)

    @staticmethod
    def _read(path: Path) -> list[RunRow]:
        """The complete rows; a torn last line (the driver killed mid-write) is cut off the file."""
        raw = path.read_bytes()
        good = raw.rfind(b"\n") + 1
        if good < len(raw):
            with path.open("r+b") as f:
                f.truncate(good)
        rows = []
        for number, line in enumerate(raw[:good].decode("utf-8").splitlines(), 1):
            if not line.strip():
                continue
            try:
                rows.append(RunRow.from_dict(json.loads(line)))
            except (ValueError, TypeError) as exc:
                raise VinumError(
                    f"line {number} of the results file is not a result row: {exc}",
                    where=Position(str(path), number, 1),
                    hint="remove that line (its run will be run again with --resume)",
                ) from None
        return rows

    def done(self) -> set[str]:
        """The keys of the combinations that have a row."""
        return {row.key for row in self.rows}

    def append(self, row: RunRow) -> None:
        """Write ``row`` as one line, flushed and fsynced: after this the run is done."""
        if self._file is None:
            self._file = self.path.open("a", encoding="utf-8")
        self._file.write(row.to_json() + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())
        self.rows.append(row)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
