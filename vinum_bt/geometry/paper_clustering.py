"""A direct transcription of the paper's Algorithm 1, kept as the benchmark baseline.

This is the linear scan as printed: every new grapevine pose is compared with every
averaged pose, merged into *each* one whose square window ``[x - r, x + r] x
[y - r, y + r]`` holds it (the paper's loop does not stop at the first match), and
appended as a new pose when it matched none. Cost per detection grows with the number
of poses. The mission uses :class:`vinum_bt.geometry.clustering.ClusterFilter`
instead; ``benchmarks/geometry_filter.py`` reports the speed ratio between the two
and ``tests/test_geometry_clustering.py`` checks they agree where the paper's
ambiguity does not matter (trunks further apart than two windows).

The only repairs are those needed to make the pseudo-code run: the window test uses
the averaged pose's coordinates (the paper writes ``tpx``/``yx``), "``ta + 1``" updates
that pose's own count, and "``gp`` is not in ``agp``" is read as "``gp`` merged into none".
"""

from __future__ import annotations

__all__ = ["PaperClusterFilter"]


class PaperClusterFilter:
    """Algorithm 1 as printed: a list of ``[x, y, ta]`` scanned in full for every detection."""

    def __init__(self, radius: float, min_hits: int = 2) -> None:
        self.radius = float(radius)
        self.min_hits = int(min_hits)
        self.agp: list[list[float]] = []  # averaged grapevine poses, each [x, y, times averaged]

    def update(self, gpx: float, gpy: float) -> list[tuple[float, float]]:
        """Feed one grapevine pose; returns the clustered grapevine trunks ``cgt``."""
        r = self.radius
        if len(self.agp) == 0:
            self.agp.append([gpx, gpy, 1.0])
        else:
            merged = False
            for pt in self.agp:
                xb, xt, yb, yt = pt[0] - r, pt[0] + r, pt[1] - r, pt[1] + r
                if xb <= gpx <= xt and yb <= gpy <= yt:
                    ta = pt[2]
                    pt[0] = (pt[0] * ta + gpx) / (ta + 1.0)
                    pt[1] = (pt[1] * ta + gpy) / (ta + 1.0)
                    pt[2] = ta + 1
                    merged = True
            if not merged:
                self.agp.append([gpx, gpy, 1.0])
        return [(p[0], p[1]) for p in self.agp if p[2] > self.min_hits]
