"""Calibrate the simulator's error model: the paper's method, through the mission tree, over seeds.

The issue asks the default robot profiles to make the paper's own method reproduce
the paper's reported arrival errors within 20% (Aliengo 3.4 +- 2.2 cm in the lab,
HyQReal 21.5 +- 17.6 cm in the field). "The paper's method" is the mission tree run
with the paper's params - :data:`vinum_bt.bench.accuracy.METHODS` ``["paper"]``: open
loop, the determinant row fit, the mask centre as trunk point - exactly as
``vinum bench accuracy`` runs it, through :func:`vinum_bt.bench.accuracy.run_mission`.
There is one implementation of the mission; this script only chooses the cases and
the seeds, pools the first-visit arrival errors per case and prints them next to the
paper's figures with the ratios sim / paper (the target: every ratio in 0.8-1.2).

The cases: HyQReal on ``default_row`` (the paper's field robot), Aliengo on
``lab_red_balls`` (the paper measured Aliengo in the lab, on red balls) and Aliengo on
``default_row`` (for reference). ``--profile-dir DIR`` reads the profiles from
``DIR/<name>.yaml`` instead of the shipped ones, which is how candidate error values
are tried without touching config/robots/.

    .venv/bin/python benchmarks/sim_calibrate.py --seeds 8
    .venv/bin/python benchmarks/sim_calibrate.py --cases hyqreal --profile-dir /tmp/try -o calib.png
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.bench.accuracy import DEFAULT_CASES, PAPER_REPORTED, Case, RunScore, run_mission  # noqa: E402

CASES: dict[str, Case] = {
    "hyqreal": DEFAULT_CASES[0],  # vineyard_row / default_row / hyqreal
    "aliengo_lab": DEFAULT_CASES[-1],  # lab_red_balls / lab_red_balls / aliengo, red-ball segmenter
    "aliengo_row": DEFAULT_CASES[3],  # vineyard_row / default_row / aliengo
}
"""The calibration cases by name, taken from the accuracy benchmark's own cases."""

TARGET = (0.8, 1.2)
"""The accepted band of sim / paper ratios, for the mean and for the std."""


def calibrate(case: Case, seeds: list[int], *, progress: bool = True) -> dict[str, object]:
    """Run the paper's method on ``case`` over ``seeds``; pooled first-visit errors (cm) and counts."""
    runs: list[RunScore] = []
    for seed in tqdm(seeds, desc=f"{case.label:30s}", unit="run", disable=not progress):
        runs.append(run_mission(case, "paper", seed))
    e = 100.0 * np.array([x for r in runs for x in r.errors_m], float)
    per_run = [100.0 * float(np.mean(r.errors_m)) if r.errors_m else math.nan for r in runs]
    return {
        "mean": float(e.mean()) if e.size else math.nan,
        "std": float(e.std()) if e.size else math.nan,
        "max": float(e.max()) if e.size else math.nan,
        "n": int(e.size),
        "visited": sum(r.visited for r in runs),
        "total": sum(r.total for r in runs),
        "skipped": sum(r.skipped for r in runs),
        "false": sum(r.false_vines for r in runs),
        "statuses": [r.status for r in runs],
        "per_run_mean": per_run,
        "errors": e.tolist(),
    }


def _plot(results: dict[str, dict[str, object]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5 * len(results), 3.5), squeeze=False)
    for ax, (name, r) in zip(axes[0], results.items()):
        ax.hist(r["errors"], bins=20, color="tab:blue", alpha=0.8)  # type: ignore[arg-type]
        pm, ps, _ = PAPER_REPORTED[Path(CASES[name].profile).stem]
        ax.axvspan(pm - ps, pm + ps, color="tab:red", alpha=0.1, label="paper mean ± std")
        ax.axvline(pm, c="tab:red", ls="--", label="paper mean")
        ax.axvline(r["mean"], c="k", label="sim mean")  # type: ignore[arg-type]
        ax.set_title(f"{CASES[name].label}: {r['mean']:.1f} ± {r['std']:.1f} cm (n={r['n']})")
        ax.set_xlabel("arm-base arrival error (cm)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--seeds", type=int, default=8, help="seeds 0..N-1 (default 8)")
    parser.add_argument("--profile-dir", type=Path, help="read each profile from DIR/<name>.yaml (candidate values)")
    parser.add_argument("-o", "--plot", type=Path, help="write histograms of the arrival errors (PNG)")
    args = parser.parse_args()
    seeds = list(range(args.seeds))
    results: dict[str, dict[str, object]] = {}
    for name in args.cases:
        case = CASES[name]
        if args.profile_dir is not None:
            case = replace(case, profile=str(args.profile_dir / f"{case.profile}.yaml"))
        results[name] = calibrate(case, seeds)
    print(f"paper method (vinum_bt.bench.accuracy.METHODS['paper']), seeds 0-{args.seeds - 1}" + (f", profiles from {args.profile_dir}" if args.profile_dir else ""))
    print(f"{'case':32s} {'sim mean':>9s} {'sim std':>8s} {'max':>6s} {'paper':>13s} {'mean ratio':>10s} {'std ratio':>9s} {'visited':>9s} {'skipped':>7s} {'false':>5s}  in band")
    ok = True
    for name, r in results.items():
        pm, ps, _ = PAPER_REPORTED[Path(CASES[name].profile).stem]
        mr, sr = r["mean"] / pm, r["std"] / ps  # type: ignore[operator]
        inside = TARGET[0] <= mr <= TARGET[1] and TARGET[0] <= sr <= TARGET[1]
        ok = ok and inside
        print(
            f"{CASES[name].label:32s} {r['mean']:7.1f}cm {r['std']:6.1f}cm {r['max']:5.1f} {pm:5.1f} ± {ps:4.1f}cm {mr:10.2f} {sr:9.2f} "
            f"{r['visited']:4d}/{r['total']:<4d} {r['skipped']:7d} {r['false']:5d}  {'yes' if inside else 'NO'}"
        )
        print(f"{'':32s} per-run means (cm): {' '.join(f'{m:.1f}' for m in r['per_run_mean'])}")  # type: ignore[union-attr]
    if args.plot:
        _plot(results, args.plot)
        print(f"wrote {args.plot}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
