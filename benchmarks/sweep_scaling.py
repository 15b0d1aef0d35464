"""Sweep scaling: the same 12-run sweep sequentially, on 2 local worker processes and on a local Ray instance.

    .venv/bin/python benchmarks/sweep_scaling.py            # default_row / HyQReal, paper + ours x 6 seeds
    .venv/bin/python benchmarks/sweep_scaling.py --seeds 3  # 6 runs

Prints each executor's wall time, the speed-up of 2 workers over 1 (target >= 1.7x)
and Ray's overhead per run against 2 local workers (target <= 5% of a run's wall
time): (Ray's sweep time - the 2 workers' sweep time) / (runs / 2), divided by the
mean wall time of a run. Starting the local Ray instance is timed apart (paid once
per sweep). Every executor must give the same rows; the load average is printed
before and after (the machine may be shared: ratios are only as steady as it is).

Because the three sweeps run one after another, a change of load between them moves
the ratios. Each sweep's *time outside runs* is measured within that sweep alone:
its wall time less the runs' own wall times (measured in the workers) shared over
its workers, per run - worker start-up, dispatch, results, the idle tail. Ray's
overhead is also given as Ray's time outside runs less the local workers', against
a run's wall time.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.bench.accuracy import Case, accuracy_combinations  # noqa: E402
from vinum_bt.sweep import LocalExecutor, RayExecutor, run_sweep  # noqa: E402


def _load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg()) + f" (1/5/15 min, {os.cpu_count()} cores)"


def _outside(run, workers: int) -> float:  # noqa: ANN001 - a SweepRun
    """The sweep's wall time not spent inside runs, per run: (wall - sum of run walls / workers) / (runs / workers)."""
    inside = sum(r.wall_s for r in run.rows) / workers
    return (run.wall_s - inside) / (len(run.rows) / workers)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=6, help="seeds per method (runs = 2 x seeds; default 6)")
    parser.add_argument("--scenario", default="default_row")
    args = parser.parse_args()
    combinations = accuracy_combinations([Case("vineyard_row", args.scenario, "hyqreal")], seeds=range(args.seeds))
    print(f"{len(combinations)} runs ({args.scenario} / hyqreal, paper + ours, seeds 0-{args.seeds - 1}); load before: {_load()}")

    import ray

    results = {}
    ray_start = 0.0
    for name, executor in (("sequential", LocalExecutor(1)), ("2 workers", LocalExecutor(2)), ("ray (2 CPUs)", RayExecutor())):
        if isinstance(executor, RayExecutor):  # started only now, so its idle processes do not slow the local runs
            started = time.perf_counter()
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="WARNING")
            ray_start = time.perf_counter() - started
        with tempfile.TemporaryDirectory() as out:
            run = run_sweep(combinations, out, executor, progress=False)
        assert not run.failed, [r.error for r in run.failed]
        results[name] = run
        mean_run = sum(r.wall_s for r in run.rows) / len(run.rows)
        print(
            f"{name:>13}: {run.wall_s:6.1f} s for {run.ran} runs (a run: {mean_run:.2f} s mean wall time;"
            f" outside runs: {_outside(run, 1 if name == 'sequential' else 2):.2f} s per run)"
        )
    ray.shutdown()

    seq, two, on_ray = results["sequential"], results["2 workers"], results["ray (2 CPUs)"]
    measures = [[r.measure() for r in run.rows] for run in (seq, two, on_ray)]
    assert measures[0] == measures[1] == measures[2], "every executor must give the same rows"
    speedup = seq.wall_s / two.wall_s
    mean_run = sum(r.wall_s for r in two.rows) / len(two.rows)
    per_run = (on_ray.wall_s - two.wall_s) / (len(combinations) / 2)
    print(f"2 workers vs sequential: {speedup:.2f}x faster (target >= 1.7x)")
    print(
        f"Ray overhead per run: {per_run:+.2f} s = {100 * per_run / mean_run:+.1f}% of a run's {mean_run:.2f} s (target <= 5%);"
        f" starting the local Ray instance: {ray_start:.1f} s once"
    )
    inside = (_outside(on_ray, 2) - _outside(two, 2)) / mean_run
    print(f"Ray overhead per run from the time outside runs: {100 * inside:+.1f}% of a run's {mean_run:.2f} s (target <= 5%)")
    print(f"identical rows on all three: yes; load after: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
