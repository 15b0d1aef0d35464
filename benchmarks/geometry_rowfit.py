"""Row fit time on 200 confirmed trunks (target: <= 2 ms per fit) for both methods.

Two rows of 100 trunks 0.8 m apart with 2 cm noise; the robot at the start of the
alley. Prints the median and 90th percentile of 200 fits per method, and the update of
a known row (the per-vine refit of the mission).

    .venv/bin/python benchmarks/geometry_rowfit.py
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from vinum_bt.geometry.rowfit import fit_row
from vinum_bt.types import Pose2D, VineTrack


def _times(fn, repeats: int = 200) -> list[float]:
    fn()
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append((time.perf_counter() - start) * 1e3)
    return out


def main() -> None:
    rng = np.random.default_rng(0)
    tracks = [VineTrack(i + 1, i * 0.8 + rng.normal(0, 0.02), 1.25 + rng.normal(0, 0.02), 3, 0.0, True) for i in range(100)]
    tracks += [VineTrack(i + 101, i * 0.8 + rng.normal(0, 0.02), -1.25 + rng.normal(0, 0.02), 3, 0.0, True) for i in range(100)]
    robot = Pose2D(-0.5, 0.0, 0.0)
    first = fit_row(tracks, robot, method="determinant")
    assert first is not None
    cases = {
        "determinant": lambda: fit_row(tracks, robot, method="determinant"),
        "ransac": lambda: fit_row(tracks, robot, method="ransac"),
        "update": lambda: fit_row(tracks, robot, method="determinant", previous=first.working),
    }
    print(f"{'method':>12} {'median ms':>10} {'p90 ms':>8}  (200 trunks, target <= 2 ms)")
    for name, fn in cases.items():
        t = sorted(_times(fn))
        print(f"{name:>12} {statistics.median(t):>10.3f} {t[int(0.9 * len(t))]:>8.3f}")


if __name__ == "__main__":
    main()
