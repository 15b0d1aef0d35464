"""``vinum sweep SPEC.yaml``: run a mission over params x scenarios x profiles x seeds (docs/sweeps.md).

The spec is checked first (every problem as file:line:col, before any run). Each
combination is one simulated mission in a worker process: ``--workers N`` local
processes (default: the core count), or ``--ray [ADDRESS]`` on Ray (no address: a
local Ray instance; ``auto`` or HOST:PORT: a running cluster). Every run's row is
appended to ``OUT/results.jsonl`` as it arrives; ``--resume`` after an interruption
(even a killed driver) runs only the combinations without a row. At the end it
prints the table per variant with 95% confidence intervals and writes summary.md,
summary.json, errors.png and effects.png to ``OUT``.

Exit codes: 0 when every run produced a mission result (whatever the missions'
outcomes, which are in the table), 1 when a run failed or its worker was lost more
often than the retries allow, 2 for a bad spec or option, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vinum_bt.cli.argtypes import number, positive

__all__ = ["register", "add_executor_args", "executor_from_args"]


_retries = number(int, low=0, high=100)  # runs again a lost task at most this often


def add_executor_args(p: argparse.ArgumentParser) -> None:
    """The options that choose where runs go and how an interrupted run resumes (shared with ``vinum bench``)."""
    p.add_argument("--workers", type=positive(int), help="local worker processes (default: the core count); with --ray, runs in flight")
    p.add_argument("--ray", nargs="?", const="", metavar="ADDRESS", help="run on Ray: no address starts a local instance; `auto` or HOST:PORT joins a cluster")
    p.add_argument("--retries", type=_retries, help="runs again a task whose worker was lost (default 2 locally, 3 on Ray)")
    p.add_argument("--resume", action="store_true", help="keep OUT's results and run only the missing combinations")
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def executor_from_args(args: argparse.Namespace, out: Path):  # noqa: ANN201 - an Executor
    """The executor the options ask for; local workers log to ``out/workers.log``."""
    from vinum_bt.sweep import make_executor

    out.mkdir(parents=True, exist_ok=True)
    return make_executor(args.workers, args.ray, retries=args.retries, log_path=out / "workers.log")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum sweep``."""
    p = subparsers.add_parser("sweep", help="run a mission over params x scenarios x profiles x seeds", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", type=Path, help="the sweep spec (YAML, docs/sweeps.md)")
    p.add_argument("--out", type=Path, help="output folder (default runs/sweep-<spec name>)")
    add_executor_args(p)
    p.set_defaults(func=sweep_command)


def sweep_command(args: argparse.Namespace) -> int:
    """Check the spec, run the missing combinations, print and write the summary."""
    from vinum_bt.sweep import expand, load_spec, run_sweep, write_report
    from vinum_bt.sweep.report import summary_markdown

    spec = load_spec(args.spec)
    combinations = expand(spec)
    out = args.out or Path("runs") / f"sweep-{spec.name}"
    executor = executor_from_args(args, out)
    try:
        run = run_sweep(combinations, out, executor, base=spec.base, resume=args.resume, progress=args.progress, desc=spec.name)
    except KeyboardInterrupt:
        print(f"the finished runs are kept in {out / 'results.jsonl'}: continue with --resume", file=sys.stderr)
        raise
    paths = write_report(run.rows, out, spec.name)
    print(summary_markdown(run.rows, spec.name))
    print(f"{run.ran} runs now, {run.resumed} from before, {run.wall_s:.1f} s; results: {out / 'results.jsonl'}")
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    for row in run.failed:
        print(f"failed: {row.variant} {row.scenario} {row.profile} seed {row.seed}: {row.outcome}: {row.error}")
    return 1 if run.failed else 0
