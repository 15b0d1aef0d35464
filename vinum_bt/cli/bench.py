"""``vinum bench accuracy``: the paper's method and ours side by side on the paper's measure.

Runs the mission trees on the simulator for every scenario, robot profile and seed
with the paper's params and with ours (:mod:`vinum_bt.bench.accuracy`), prints one
Markdown table (mean, std, max arm-base arrival error; vines visited and skipped;
false vines approached; mission time; the closed loop's final residual; the paper's
reported figures) and writes ``accuracy.md``, ``accuracy.json`` and ``accuracy.png``
to ``--out``. ``--quick`` runs the default row with HyQReal and the lab with Aliengo.

It is a sweep (docs/sweeps.md) with a built-in spec: the runs go to ``--workers``
local processes (default: the core count) or to Ray (``--ray [ADDRESS]``), every
run's row lands in ``OUT/results.jsonl`` as it finishes, and ``--resume`` after an
interruption runs only the missing ones (without it, earlier results are replaced).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from vinum_bt.cli.sweep import add_executor_args, executor_from_args

__all__ = ["register"]


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum bench accuracy``."""
    p = subparsers.add_parser("bench", help="benchmarks that run whole missions", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="bench", metavar="BENCHMARK")
    a = sub.add_parser("accuracy", help="arrival accuracy: the paper's method vs ours", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--quick", action="store_true", help="only default_row/hyqreal and lab_red_balls/aliengo")
    a.add_argument("--seeds", type=_count, default=3, help="seeds 0..N-1 per case and method (default 3)")
    a.add_argument("--out", type=Path, default=Path("runs/accuracy"), help="folder for accuracy.md/.json/.png and results.jsonl (default runs/accuracy)")
    add_executor_args(a)
    a.set_defaults(func=accuracy_command)


def accuracy_command(args: argparse.Namespace) -> int:
    """Run the benchmark, print the table, write the files."""
    from vinum_bt.bench.accuracy import DEFAULT_CASES, QUICK_CASES, run_benchmark

    result = run_benchmark(QUICK_CASES if args.quick else DEFAULT_CASES, seeds=range(args.seeds), executor=executor_from_args(args, args.out),
                           out_dir=args.out, resume=args.resume, progress=args.progress)
    paths = result.write(args.out)
    print(result.markdown())
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    failed = [r for r in result.runs if r.failed]
    for row in failed:
        print(f"failed: {row.variant} {row.scenario} {row.profile} seed {row.seed}: {row.outcome}: {row.error}")
    return 1 if failed else 0
