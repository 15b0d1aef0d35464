"""``vinum bench accuracy`` and ``vinum bench robustness``: the paper's method and ours side by side.

``accuracy`` (default 10 seeds) runs the shipped scenarios on the paper's measure;
``robustness`` generates vineyard variants nobody shipped
(:mod:`vinum_bt.bench.robustness`: spacing 0.5-1.2 m, bark shades, clutter across and
beside the row, 6 cm jitter, fog, low light, a missing vine) and tables vines visited,
false vines, suspected-missing vines, silent misses (a missed vine and exit 0), the
error's mean with its 95% interval, p95 and max, into ``robustness.md/.json/.png``.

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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vinum_bt.cli.argtypes import number
from vinum_bt.cli.sweep import add_executor_args, executor_from_args

__all__ = ["register"]


_count = number(int, low=1, high=10_000)  # seeds per case: 10 000 runs of a case is beyond any benchmark


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum bench accuracy``."""
    p = subparsers.add_parser("bench", help="benchmarks that run whole missions", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="bench", metavar="BENCHMARK")
    a = sub.add_parser("accuracy", help="arrival accuracy: the paper's method vs ours", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("--quick", action="store_true", help="only default_row/hyqreal and lab_red_balls/aliengo")
    a.add_argument("--seeds", type=_count, default=10, help="seeds 0..N-1 per case and method (default 10)")
    a.add_argument("--out", type=Path, default=Path("runs/accuracy"), help="folder for accuracy.md/.json/.png and results.jsonl (default runs/accuracy)")
    add_executor_args(a)
    a.set_defaults(func=accuracy_command)
    r = sub.add_parser("robustness", help="generated vineyard variants: the paper's method vs ours", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("--seeds", type=_count, default=2, help="seeds 0..N-1 per variant and method (default 2)")
    r.add_argument("--profile", default="hyqreal", help="robot profile (default hyqreal)")
    r.add_argument("--only", action="append", default=[], metavar="VARIANT", help="run only this variant (repeatable)")
    r.add_argument("--out", type=Path, default=Path("runs/robustness"), help="folder for the variants, results.jsonl and robustness.md/.json/.png (default runs/robustness)")
    add_executor_args(r)
    r.set_defaults(func=robustness_command)


def accuracy_command(args: argparse.Namespace) -> int:
    """Run the benchmark, print the table, write the files."""
    from vinum_bt.bench.accuracy import DEFAULT_CASES, QUICK_CASES, run_benchmark

    result = run_benchmark(
        QUICK_CASES if args.quick else DEFAULT_CASES,
        seeds=range(args.seeds),
        executor=executor_from_args(args, args.out),
        out_dir=args.out,
        resume=args.resume,
        progress=args.progress,
    )
    return _report(result, args.out, lambda row: f"{row.variant} {row.scenario} {row.profile} seed {row.seed}")


def robustness_command(args: argparse.Namespace) -> int:
    """Generate the variants, run them, print the table, write the files."""
    from vinum_bt.bench.robustness import VARIANTS, run_robustness
    from vinum_bt.errors import VinumError
    from vinum_bt.resources import config_path

    config_path("robots", args.profile)  # a bad profile is refused before any run
    names = [v.name for v in VARIANTS]
    unknown = [n for n in args.only if n not in names]
    if unknown:
        raise VinumError(f"--only: unknown variant(s) {', '.join(unknown)}", hint=f"variants: {', '.join(names)}")
    variants = [v for v in VARIANTS if not args.only or v.name in args.only]
    result = run_robustness(
        args.out, range(args.seeds), profile=args.profile, variants=variants, executor=executor_from_args(args, args.out), resume=args.resume, progress=args.progress
    )
    return _report(result, args.out, lambda row: f"{row.variant} {row.scenario} seed {row.seed}")


def _report(result: Any, out: Path, name: Callable[[Any], str]) -> int:
    """Write a benchmark's files, print its table and every failed run (named by ``name``); 1 if any failed."""
    paths = result.write(out)
    print(result.markdown())
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    failed = [r for r in result.runs if r.failed]
    for row in failed:
        print(f"failed: {name(row)}: {row.outcome}: {row.error}")
    return 1 if failed else 0
