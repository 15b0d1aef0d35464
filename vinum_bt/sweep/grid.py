"""The runs of a sweep: every variant x param point x scenario x profile x seed, each with a stable key.

A :class:`Combination` is one mission run. Its :attr:`~Combination.key` hashes what
decides the run (variant, tree, params, scenario, profile, seed, time limit), so the
results file can tell which runs are done and ``--resume`` never runs one twice.
:func:`expand` lists a spec's combinations seed by seed (every variant at seed 0
first), so a sweep stopped half way has compared every variant on the seeds it ran.
Random params are drawn from ``sample_seed``: the same spec always gives the same runs.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field
from typing import Any

from vinum_bt.sweep.spec import SweepSpec

__all__ = ["Combination", "expand", "param_points"]


@dataclass(frozen=True)
class Combination:
    """One run: a variant's tree with its params on a scenario, a robot profile and a seed.

    ``params`` are every override the run passes to the tree (the variant's and the
    param point's); ``varied`` the point's values of the params the sweep varies.
    """

    variant: str
    tree: str
    params: dict[str, Any]
    scenario: str
    profile: str
    seed: int
    max_time: float = 900.0
    varied: dict[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """A stable id of the run (hex); equal for equal runs, whatever the order of params."""
        ident = {
            "variant": self.variant,
            "tree": self.tree,
            "params": self.params,
            "scenario": self.scenario,
            "profile": self.profile,
            "seed": self.seed,
            "max_time": self.max_time,
        }
        return hashlib.sha256(json.dumps(ident, sort_keys=True, default=str).encode()).hexdigest()[:16]


def param_points(spec: SweepSpec) -> list[dict[str, Any]]:
    """Every param point: the grid's cartesian product, times each random draw."""
    import numpy as np

    names = list(spec.grid)
    points = [dict(zip(names, values)) for values in itertools.product(*(spec.grid[n] for n in names))]
    if not spec.random:
        return points
    rng = np.random.default_rng(spec.sample_seed)
    draws = [{name: dist.draw(rng) for name, dist in spec.random.items()} for _ in range(spec.samples)]
    return [{**point, **draw} for point in points for draw in draws]


def expand(spec: SweepSpec) -> list[Combination]:
    """The spec's runs, seed by seed; varied = the params with more than one value, and the random ones."""
    varying = [n for n, values in spec.grid.items() if len(values) > 1] + list(spec.random)
    points = param_points(spec)
    return [
        Combination(variant.name, variant.tree, {**variant.params, **point}, scenario, profile, seed, spec.max_time, {n: point[n] for n in varying})
        for seed in spec.seeds
        for scenario in spec.scenarios
        for profile in spec.profiles
        for variant in spec.variants
        for point in points
    ]
