"""Sweeps: many simulated missions over params x scenarios x profiles x seeds, on local processes or Ray.

    spec = load_spec("sweeps/compare.yaml")            # every problem positioned, before any run
    run = run_sweep(expand(spec), "runs/compare", make_executor(2, None), base=spec.base)
    write_report(run.rows, "runs/compare", spec.name)   # summary.md/.json, errors.png, effects.png

:mod:`~vinum_bt.sweep.spec` reads the YAML spec, :mod:`~vinum_bt.sweep.grid` lists
its runs (:class:`Combination`, each with a stable key), :mod:`~vinum_bt.sweep.task`
is the one task function every executor runs, :mod:`~vinum_bt.sweep.executors` the
local process pool and Ray, :mod:`~vinum_bt.sweep.results` the append-only
``results.jsonl``, :mod:`~vinum_bt.sweep.driver` ties them together with a progress
bar, :mod:`~vinum_bt.sweep.summary`, :mod:`~vinum_bt.sweep.plot` and
:mod:`~vinum_bt.sweep.report` make the tables and plots. See docs/sweeps.md.
"""

from vinum_bt.sweep.driver import SweepRun, run_sweep
from vinum_bt.sweep.executors import LocalExecutor, RayExecutor, make_executor
from vinum_bt.sweep.grid import Combination, expand
from vinum_bt.sweep.report import write_report
from vinum_bt.sweep.results import ResultsFile, RunRow
from vinum_bt.sweep.spec import SweepSpec, load_spec

__all__ = ["load_spec", "SweepSpec", "expand", "Combination", "run_sweep", "SweepRun", "make_executor", "LocalExecutor", "RayExecutor", "RunRow", "ResultsFile", "write_report"]
