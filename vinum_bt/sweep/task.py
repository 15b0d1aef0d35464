"""The task every executor runs: one combination, with the files it needs, in a worker process.

A tree, scenario or profile named by path travels inside the :class:`Task` (its
text, and for a tree every file it imports, keeping their layout), so a worker on
another machine needs only vinum_bt installed; built-in names resolve on the worker.
:func:`run_task` writes the shipped files into a folder of the worker's temp dir
named by their digest, runs the mission through
:func:`vinum_bt.bench.mission.simulate_mission` and returns the :class:`RunRow`. It
never raises: a run that fails is a row with outcome ``error``. The local executor
and Ray call this same function.
"""

from __future__ import annotations

import hashlib
import os
import socket
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from vinum_bt.sweep.grid import Combination
from vinum_bt.sweep.results import RunRow, error_stats
from vinum_bt.sweep.spec import is_path, locate

__all__ = ["Task", "make_tasks", "run_task", "lost_row"]


@dataclass(frozen=True)
class Task:
    """A combination and the files it ships: ``files`` maps a relative path to its text.

    ``tree_file``, ``scenario_file`` and ``profile_file`` name the shipped file of each
    (a key of ``files``), or are '' when the combination names a built-in one.
    """

    combination: Combination
    files: dict[str, str] = field(default_factory=dict)
    tree_file: str = ""
    scenario_file: str = ""
    profile_file: str = ""


class _Shipper:
    """Reads each named file once; a tree brings its imports along."""

    def __init__(self, base: str | Path) -> None:
        self.base = base
        self.cache: dict[tuple[str, str], tuple[dict[str, str], str]] = {}

    def ship(self, kind: str, text: str) -> tuple[dict[str, str], str]:
        if not is_path(text):
            return {}, ""
        if (kind, text) not in self.cache:
            from vinum_bt.yamlpos import read_text

            path = Path(locate(text, self.base))
            if kind == "tree":
                from vinum_bt.tree import load_tree

                paths = [Path(p).resolve() for p in load_tree(path).files]
                root = Path(os.path.commonpath([p.parent for p in paths]))
                files = {f"tree/{p.relative_to(root)}": read_text(p) for p in paths}
                self.cache[kind, text] = files, f"tree/{paths[0].relative_to(root)}"
            else:
                self.cache[kind, text] = {f"{kind}/{path.name}": read_text(path)}, f"{kind}/{path.name}"
        return self.cache[kind, text]


def make_tasks(combinations: Sequence[Combination], base: str | Path = ".") -> list[Task]:
    """One task per combination; paths in them are relative to ``base`` (the spec's folder)."""
    shipper = _Shipper(base)
    tasks = []
    for c in combinations:
        (tree_files, tree), (scenario_files, scenario), (profile_files, profile) = (
            shipper.ship("tree", c.tree),
            shipper.ship("scenario", c.scenario),
            shipper.ship("profile", c.profile),
        )
        tasks.append(Task(c, {**tree_files, **scenario_files, **profile_files}, tree, scenario, profile))
    return tasks


def _materialise(files: dict[str, str]) -> Path:
    """Write ``files`` under a folder named by their digest (once per machine); returns the folder."""
    digest = hashlib.sha256(repr(sorted(files.items())).encode()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / "vinum-sweep-files" / digest
    for name, text in files.items():
        target = folder / name
        if target.is_file() and target.read_text(encoding="utf-8") == text:
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        partial = target.with_name(f".{target.name}.{os.getpid()}")
        partial.write_text(text, encoding="utf-8")
        os.replace(partial, target)  # atomic: two workers on one machine may write the same file
    return folder


def _row(c: Combination, outcome: str, **values: object) -> RunRow:
    return RunRow(c.key, c.variant, c.tree, c.params, c.varied, c.scenario, c.profile, c.seed, outcome, **values)  # type: ignore[arg-type]


def run_task(task: Task, attempt: int | None = None) -> RunRow:
    """Run the task's mission and return its row (outcome ``error`` when it raised)."""
    from vinum_bt.bench.mission import simulate_mission

    c = task.combination
    worker = f"{socket.gethostname()}:{os.getpid()}"
    started = time.perf_counter()
    try:
        folder = _materialise(task.files) if task.files else Path(".")
        tree, scenario, profile = (str(folder / f) if f else name for f, name in ((task.tree_file, c.tree), (task.scenario_file, c.scenario), (task.profile_file, c.profile)))
        score = simulate_mission(tree, scenario, profile, c.params, c.seed, max_time=c.max_time)
    except Exception as exc:  # noqa: BLE001 - a failed run is reported as its row, whatever failed
        message = "; ".join(d.format() for d in getattr(exc, "diagnostics", [])) or f"{type(exc).__name__}: {exc}"
        return _row(c, "error", error=message, wall_s=time.perf_counter() - started, attempts=attempt, worker=worker)
    return _row(
        c,
        score.outcome,
        exit_code=score.exit_code,
        total=score.total,
        visited=score.visited,
        skipped=score.skipped,
        false_vines=score.false_vines,
        suspected_missing=score.suspected_missing,
        errors_m=score.errors_m,
        residuals_m=score.residuals_m,
        **error_stats(score.errors_m),
        mission_time_s=score.duration_s,
        wall_s=time.perf_counter() - started,
        attempts=attempt,
        worker=worker,
    )


def lost_row(task: Task, why: str, attempts: int | None) -> RunRow:
    """The row of a run whose worker was lost more often than the retries allow."""
    return _row(task.combination, "lost", error=why, attempts=attempts)
