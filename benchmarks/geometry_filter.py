"""Clustering filter throughput: the hashed filter vs the paper's linear scan (Algorithm 1).

Fills each filter with N flat tracks (a grid of trunks 1 m apart, well beyond the 0.3 m
window), then times detections landing on random existing tracks. Prints updates per
second for both and their ratio at N = 10, 1,000 and 100,000. The paper's scan costs
O(N) per detection, the hashed filter O(1).

    .venv/bin/python benchmarks/geometry_filter.py
"""

from __future__ import annotations

import time

import numpy as np
from tqdm import tqdm

from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.paper_clustering import PaperClusterFilter


def _rate(update, detections: np.ndarray, budget_s: float = 1.0) -> float:
    done, start = 0, time.perf_counter()
    for x, y in detections:
        update(float(x), float(y))
        done += 1
        if time.perf_counter() - start > budget_s:
            break
    return done / (time.perf_counter() - start)


def main() -> None:
    rng = np.random.default_rng(0)
    print(f"{'tracks':>8} {'hashed upd/s':>14} {'paper upd/s':>13} {'ratio':>8}")
    for n in tqdm((10, 1_000, 100_000), desc="track counts", leave=False):
        side = int(np.ceil(np.sqrt(n)))
        trunks = np.array([(i % side, i // side) for i in range(n)], dtype=float)
        hashed, paper = ClusterFilter(0.3, 2), PaperClusterFilter(0.3, 2)
        for x, y in trunks:
            hashed.update(x, y)
        paper.agp = [[x, y, 1.0] for x, y in trunks]  # same flat state, without an O(N^2) fill
        picks = trunks[rng.integers(0, n, size=200_000)] + rng.uniform(-0.05, 0.05, size=(200_000, 2))
        fast = _rate(hashed.update, picks)
        slow = _rate(paper.update, picks[:20_000])
        tqdm.write(f"{n:>8} {fast:>14,.0f} {slow:>13,.0f} {fast / slow:>7.1f}x")


if __name__ == "__main__":
    main()
