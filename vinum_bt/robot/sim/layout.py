"""Where every object of a scenario stands: the ground truth of one simulated run.

:func:`make_layout` turns a :class:`~vinum_bt.robot.sim.scenario.Scenario` and a seed
into concrete positions: the targets (vine trunks, or the lab's balls) with their row,
index and local row direction, the posts, the clutter stakes and the wire polylines.
It is pure numpy, so the pybullet world (:mod:`vinum_bt.robot.sim.world`), the scoring
(:mod:`vinum_bt.robot.sim.scoring`) and the top-down plots all read the same truth.

Rows are parallel curves: row ``r`` is row 0 moved ``r * spacing`` along the left
normal; with ``curvature`` k a row is a circular arc whose heading turns by k radians
per metre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vinum_bt.robot.sim.scenario import Colour, Scenario

__all__ = ["Placed", "Layout", "make_layout", "row_point"]


@dataclass(frozen=True)
class Placed:
    """One object in the world.

    ``kind`` is ``vine``, ``ball``, ``post`` or ``stake``; ``id`` is unique per kind
    (targets are numbered along row 0 first, then row 1, ...); ``tangent`` is the unit
    direction of the nearest row at the object; ``z`` the height of the object's centre.
    """

    kind: str
    id: int
    x: float
    y: float
    radius: float
    height: float
    colour: Colour
    row: int = 0
    index: int = -1
    tangent: tuple[float, float] = (1.0, 0.0)
    z: float = 0.0

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)


@dataclass(frozen=True)
class Layout:
    """The placed objects of one run and the rows' centre polylines (N x 2 arrays)."""

    targets: tuple[Placed, ...]
    posts: tuple[Placed, ...]
    stakes: tuple[Placed, ...]
    rows: tuple[np.ndarray, ...]
    missing: tuple[tuple[int, int], ...]

    def nearest_row_tangent(self, x: float, y: float) -> tuple[float, float]:
        """The row direction at the row point nearest to ``(x, y)``."""
        best, tangent = math.inf, (1.0, 0.0)
        for line in self.rows:
            d = np.hypot(line[:, 0] - x, line[:, 1] - y)
            i = int(np.argmin(d))
            if d[i] < best:
                j = min(i + 1, len(line) - 1)
                k = j - 1 if j > 0 else 0
                seg = line[j] - line[k]
                norm = float(np.hypot(*seg)) or 1.0
                best, tangent = float(d[i]), (float(seg[0] / norm), float(seg[1] / norm))
        return tangent


def row_point(scenario: Scenario, row: int, s: float) -> tuple[float, float, float]:
    """Point and heading ``(x, y, heading)`` at arc length ``s`` along row ``row``."""
    rows = scenario.rows
    ox, oy = rows.origin
    h0, k = rows.heading, rows.curvature
    if abs(k) < 1e-9:
        x, y, h = ox + s * math.cos(h0), oy + s * math.sin(h0), h0
    else:
        h = h0 + k * s
        x = ox + (math.sin(h) - math.sin(h0)) / k
        y = oy - (math.cos(h) - math.cos(h0)) / k
    offset = row * rows.spacing
    return (x - offset * math.sin(h), y + offset * math.cos(h), h)


def _jittered(rng: np.random.Generator, base: Colour, spread: int) -> Colour:
    if spread <= 0:
        return base
    shift = rng.integers(-spread, spread + 1, size=3)
    return tuple(int(np.clip(c + d, 0, 255)) for c, d in zip(base, shift))  # type: ignore[return-value]


def make_layout(scenario: Scenario, seed: int = 0) -> Layout:
    """Place every object of ``scenario``; the same seed gives the same vineyard."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7001]))
    rows = scenario.rows
    spacing = rows.vine_spacing
    length = (rows.vines - 1) * spacing
    targets: list[Placed] = []
    missing: list[tuple[int, int]] = []
    posts: list[Placed] = []
    lines: list[np.ndarray] = []
    ball = scenario.targets == "ball"
    for r in range(rows.count):
        for i in range(rows.vines):
            jitter = rng.normal(0.0, rows.jitter, size=2) if rows.jitter > 0 else np.zeros(2)
            colour = _jittered(rng, scenario.trunk.colour, scenario.trunk.colour_jitter)
            dropped = rng.random() < rows.missing_probability
            if i in rows.missing or dropped:
                missing.append((r, i))
                continue
            x, y, h = row_point(scenario, r, i * spacing)
            tangent = (math.cos(h), math.sin(h))
            if ball:
                b = scenario.ball
                targets.append(Placed("ball", len(targets), x + jitter[0], y + jitter[1], b.radius, 2 * b.radius, b.colour, r, i, tangent, b.height))
            else:
                t = scenario.trunk
                odd = i in t.odd_vines
                diameter = t.odd_diameter if odd and t.odd_diameter is not None else t.diameter
                bark = t.odd_colour if odd and t.odd_colour is not None else colour
                targets.append(Placed("vine", len(targets), x + jitter[0], y + jitter[1], diameter / 2, t.height, bark, r, i, tangent, t.height / 2))
        samples = np.arange(-spacing / 2, length + spacing / 2 + 1e-9, 0.1)
        lines.append(np.array([row_point(scenario, r, s)[:2] for s in samples]))
        if scenario.posts is not None and not ball:
            p = scenario.posts
            stations = [-spacing / 2, length + spacing / 2]
            stations += [(k * p.every - 0.5) * spacing for k in range(1, rows.vines) if k * p.every < rows.vines]
            for s in sorted(stations):
                x, y, h = row_point(scenario, r, s)
                posts.append(Placed("post", len(posts), x, y, p.width / 2, p.height, p.colour, r, -1, (math.cos(h), math.sin(h)), p.height / 2))
    stakes: list[Placed] = []
    c = scenario.clutter
    for _ in range(c.count):
        r = int(rng.integers(0, rows.count))
        s = float(rng.uniform(0.0, max(length, spacing)))
        side = 1.0 if rng.random() < 0.5 else -1.0
        off = float(rng.uniform(c.offset[0], c.offset[1])) * side
        x, y, h = row_point(scenario, r, s)
        stakes.append(
            Placed("stake", len(stakes), x - off * math.sin(h), y + off * math.cos(h), c.diameter / 2, c.height, c.colour, r, -1, (math.cos(h), math.sin(h)), c.height / 2)
        )
    layout = Layout(tuple(targets), tuple(posts), (), tuple(lines), tuple(missing))
    for x, y in c.at:
        stakes.append(Placed("stake", len(stakes), x, y, c.diameter / 2, c.height, c.colour, -1, -1, layout.nearest_row_tangent(x, y), c.height / 2))
    return Layout(tuple(targets), tuple(posts), tuple(stakes), tuple(lines), tuple(missing))
