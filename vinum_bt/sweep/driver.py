"""Running a sweep: the combinations not yet in the results file, on an executor, with a progress bar.

:func:`run_sweep` opens the output folder's ``results.jsonl`` (with ``resume``, the
rows already there mark their combinations done), runs the rest on the executor,
appends each row the moment it arrives and shows a progress bar with the ETA and the
count of failed runs. It returns the rows of the given combinations in their order.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from vinum_bt.sweep.executors import Executor
from vinum_bt.sweep.grid import Combination
from vinum_bt.sweep.results import ResultsFile, RunRow
from vinum_bt.sweep.task import make_tasks

__all__ = ["SweepRun", "run_sweep"]


@dataclass
class SweepRun:
    """The rows of a sweep's combinations, how many ran now and how many were done before."""

    rows: list[RunRow]
    ran: int
    resumed: int
    wall_s: float

    @property
    def failed(self) -> list[RunRow]:
        return [r for r in self.rows if r.failed]


def run_sweep(
    combinations: Sequence[Combination],
    out_dir: str | Path,
    executor: Executor,
    *,
    base: str | Path = ".",
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    desc: str = "sweep",
) -> SweepRun:
    """Run every combination without a row in ``out_dir/results.jsonl``; paths are relative to ``base``.

    Without ``resume`` the results file must be empty, or ``overwrite`` empties it first.
    """
    from tqdm import tqdm

    results = ResultsFile.open(out_dir, resume=resume, overwrite=overwrite)
    done = results.done()
    todo = [c for c in combinations if c.key not in done]
    tasks = make_tasks(todo, base)
    bar = tqdm(total=len(combinations), initial=len(combinations) - len(todo), desc=desc, unit="run", disable=not progress, dynamic_ncols=True)
    failed = 0

    def on_row(row: RunRow) -> None:
        nonlocal failed
        results.append(row)
        failed += row.failed
        bar.update(1)
        bar.set_postfix_str(f"last: {row.variant} seed {row.seed} {row.outcome}" + (f", {failed} failed" if failed else ""))

    started = time.perf_counter()
    try:
        executor.run(tasks, on_row)
    finally:
        results.close()
        bar.close()
    first: dict[str, RunRow] = {}
    for row in results.rows:
        first.setdefault(row.key, row)
    rows = [first[c.key] for c in combinations if c.key in first]
    return SweepRun(rows, len(todo), len(combinations) - len(todo), time.perf_counter() - started)
