"""``vinum bench accuracy``: the paper's method and ours side by side on the paper's measure.

Runs the mission trees on the simulator for every scenario, robot profile and seed
with the paper's params and with ours (:mod:`vinum_bt.bench.accuracy`), prints one
Markdown table (mean, std, max arm-base arrival error; vines visited and skipped;
false vines approached; mission time; the closed loop's final residual; the paper's
reported figures) and writes ``accuracy.md``, ``accuracy.json`` and ``accuracy.png``
to ``--out``. ``--quick`` runs the default row with HyQReal and the lab with Aliengo.
"""

from __future__ import annotations

import argparse
from pathlib import Path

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
    a.add_argument("--out", type=Path, default=Path("runs/accuracy"), help="folder for accuracy.md/.json/.png (default runs/accuracy)")
    a.set_defaults(func=accuracy_command)


def accuracy_command(args: argparse.Namespace) -> int:
    """Run the benchmark, print the table, write the files."""
    from vinum_bt.bench.accuracy import DEFAULT_CASES, QUICK_CASES, run_benchmark

    result = run_benchmark(QUICK_CASES if args.quick else DEFAULT_CASES, seeds=range(args.seeds))
    paths = result.write(args.out)
    print(result.markdown())
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0
