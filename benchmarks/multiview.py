"""Multi-view confirmation: does a search step plus ``min_views: 2`` lose vines or time?

    .venv/bin/python benchmarks/multiview.py --seeds 1

Runs our method (:data:`vinum_bt.bench.accuracy.METHODS` ``ours``) on the accuracy
benchmark's cases twice per seed: as the tree ships, and with the initial search
stepping ``--step`` metres (``search_step``; the default -0.4 steps back) and vines confirmed only from two
viewpoints (``min_views: 2``). Prints, per case, vines visited / skipped / false
vines approached and mission time of each, and the time ratio multi-view / single.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tqdm import tqdm  # noqa: E402

from vinum_bt.bench.accuracy import DEFAULT_CASES, run_mission  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per case (default 1)")
    parser.add_argument("--step", type=float, default=-0.4, help="search_step of the multi-view variant (m; negative steps back)")
    args = parser.parse_args()
    variants = {"single": {}, "multi": {"search_step": args.step, "min_views": 2}}
    jobs = [(case, name, seed) for case in DEFAULT_CASES for name in variants for seed in range(args.seeds)]
    totals: dict[tuple[str, str], list] = {}
    for case, name, seed in tqdm(jobs, desc="missions"):
        run = run_mission(replace(case, fixed={**case.fixed, **variants[name]}), "ours", seed)
        totals.setdefault((case.label, name), []).append(run)
    print("| case | variant | visited | skipped | false vines | mean error (cm) | time (s) | time ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for case in DEFAULT_CASES:
        base = sum(r.duration_s for r in totals[(case.label, "single")])
        for name in variants:
            runs = totals[(case.label, name)]
            time = sum(r.duration_s for r in runs)
            visited = f"{sum(r.visited for r in runs)}/{sum(r.total for r in runs)}"
            errors = [e for r in runs for e in r.errors_m]
            mean = f"{100 * sum(errors) / len(errors):.1f}" if errors else "-"
            print(f"| {case.label} | {name} | {visited} | {sum(r.skipped for r in runs)} | {sum(r.false_vines for r in runs)} | {mean} | {time:.1f} | {time / base:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
