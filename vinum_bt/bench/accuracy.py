"""The accuracy benchmark: the paper's method and ours, side by side, on the paper's measure.

The paper reports how far the arm base arrived from where it should be (Aliengo in
the lab 3.4 +- 2.2 cm, HyQReal in the field 21.5 +- 17.6 cm). This module runs the
mission trees on the simulator, on the same scenarios and seeds, with two sets of
tree params:

* ``paper`` - open loop, the determinant row fit (eq. 2), the mask centre with
  single-point depth (``trunk_point: center``), the paper's clustering;
* ``ours`` - closed-loop arrival (``closed_loop: true``, trees/subtrees/closed_loop.yaml),
  the robust RANSAC + TLS row fit, mask-based trunk points (``lower_band``) and the
  fog-robust bark segmenter.

A :class:`Case` fixes the tree, the scenario, the robot profile, the params the
scene itself dictates (the lab's red balls are found by colour, whatever the method)
and each method's best params for the scene (on the balls the paper takes the mask
centre; ours fits the ball's silhouette, ``trunk_point: sphere``, and corrects down
to 1 cm). The benchmark is a sweep (:mod:`vinum_bt.sweep`): :func:`accuracy_combinations`
is its built-in spec, every case x method x seed, each method a variant.
:func:`run_benchmark` runs them on an executor (local processes or Ray, with a
progress bar and a resumable ``results.jsonl``) and returns a :class:`BenchResult`
whose :meth:`~BenchResult.markdown` is the sweep's summary table per case and method
(mean with its 95% interval, std, p95 and max arrival error, vines visited and
skipped of the total, false vines approached, mission time and the final residual
the closed loop measured) plus the paper's reported figures as reference rows.
:meth:`~BenchResult.write` saves ``accuracy.md``, ``accuracy.json`` and
``accuracy.png`` (the error distributions). :func:`run_mission` runs one case with
one method in this process (for the benchmarks/ scripts).
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.sweep.executors import Executor, LocalExecutor
from vinum_bt.sweep.grid import Combination
from vinum_bt.sweep.results import RunRow
from vinum_bt.sweep.summary import HEADER, Group, markdown, summarize

__all__ = ["Case", "RunScore", "BenchResult", "METHODS", "DEFAULT_CASES", "QUICK_CASES", "PAPER_REPORTED", "run_mission", "run_benchmark", "accuracy_combinations"]

METHODS: dict[str, dict[str, Any]] = {
    "paper": {
        "closed_loop": False,
        "row_method": "determinant",
        "trunk_point": "center",
        "segmenter": "bark",
        "row_window": 0.0,
        "range_weighting": False,
        "cluster_spacing_fraction": 0.0,
        "lateral_tolerance": 0.4,
    },
    "ours": {"closed_loop": True, "row_method": "ransac", "trunk_point": "lower_band", "segmenter": "bark_robust"},
}
"""Tree params of each method (a case's ``fixed`` and ``per_method`` params win)."""

PAPER_REPORTED = {"hyqreal": (21.5, 17.6, "field, HyQReal"), "aliengo": (3.4, 2.2, "lab, Aliengo")}
"""The paper's reported arrival error, mean and std in cm, per robot."""


@dataclass(frozen=True)
class Case:
    """One benchmark setting: a tree on a scenario with a robot profile.

    ``fixed`` params beat the method's, for every method; ``per_method`` params (by
    method name) beat both: what a method does best in this scene.
    """

    tree: str
    scenario: str
    profile: str
    fixed: dict[str, Any] = field(default_factory=dict)
    per_method: dict[str, dict[str, Any]] = field(default_factory=dict)

    def params(self, method: str) -> dict[str, Any]:
        """The tree params ``method`` runs with on this case."""
        return {**METHODS[method], **self.fixed, **self.per_method.get(method, {})}

    @property
    def label(self) -> str:
        return f"{Path(self.scenario).stem} / {Path(self.profile).stem}"


_LAB = {"segmenter": "red_balls"}
_LAB_METHODS: dict[str, dict[str, Any]] = {"paper": {"trunk_point": "center"}, "ours": {"trunk_point": "sphere", "residual_tolerance": 0.01}}

DEFAULT_CASES = (
    Case("vineyard_row", "default_row", "hyqreal"),
    Case("vineyard_row", "fog", "hyqreal"),
    Case("vineyard_row", "false_positives", "hyqreal"),
    Case("vineyard_row", "default_row", "aliengo"),
    Case("lab_red_balls", "lab_red_balls", "aliengo", _LAB, _LAB_METHODS),
)
QUICK_CASES = (DEFAULT_CASES[0], DEFAULT_CASES[-1])


@dataclass
class RunScore:
    """The outcome of one mission run (one case, method and seed)."""

    method: str
    scenario: str
    profile: str
    seed: int
    status: str
    errors_m: list[float]
    visited: int
    total: int
    skipped: int
    false_vines: int
    duration_s: float
    residuals_m: list[float]
    wall_s: float


def run_mission(case: Case, method: str, seed: int, *, max_time: float = 900.0) -> RunScore:
    """Run ``case`` with ``method``'s params on the simulator with ``seed``, in this process; score it."""
    from vinum_bt.bench.mission import simulate_mission

    s = simulate_mission(case.tree, case.scenario, case.profile, case.params(method), seed, max_time=max_time)
    return RunScore(method, case.scenario, case.profile, seed, s.outcome, s.errors_m, s.visited, s.total, s.skipped, s.false_vines, s.duration_s, s.residuals_m, s.wall_s)


def accuracy_combinations(
    cases: Sequence[Case] = DEFAULT_CASES, seeds: Sequence[int] = (0, 1, 2), methods: Sequence[str] = ("paper", "ours"), *, max_time: float = 900.0
) -> list[Combination]:
    """The benchmark's built-in sweep spec: every case x method x seed, seed by seed; the method is the variant."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        from vinum_bt.errors import VinumError

        raise VinumError(f"unknown benchmark method(s): {', '.join(unknown)}", hint=f"use: {', '.join(METHODS)}")
    return [Combination(method, case.tree, case.params(method), case.scenario, case.profile, seed, max_time) for seed in seeds for case in cases for method in methods]


def _references(groups: Sequence[Group]) -> list[dict[str, str]]:
    refs = []
    for profile in sorted({g.profile for g in groups}):
        if profile in PAPER_REPORTED:
            mean, std, where = PAPER_REPORTED[profile]
            refs.append({"variant": "paper (reported)", "scenario": where, "profile": profile, "mean (cm)": f"{mean:.1f}", "std (cm)": f"{std:.1f}"})
    return refs


@dataclass
class BenchResult:
    """Every run's row, and the sweep's summary per case and method."""

    runs: list[RunRow]
    groups: list[Group]
    seeds: list[int]

    def markdown(self) -> str:
        """The table as Markdown, with the paper's reported figures as reference rows."""
        return markdown(self.groups, _references(self.groups))

    def to_dict(self) -> dict[str, Any]:
        return {
            "columns": list(HEADER),
            "seeds": self.seeds,
            "methods": METHODS,
            "paper_reported_cm": {k: {"mean": v[0], "std": v[1], "setting": v[2]} for k, v in PAPER_REPORTED.items()},
            "rows": [g.to_dict() for g in self.groups],
            "runs": [asdict(r) for r in self.runs],
        }

    def plot(self, path: str | Path) -> None:
        """Box plots of the arrival errors per case, the methods side by side, the paper's reported means dashed (PNG)."""
        from vinum_bt.sweep.plot import plot_errors

        title = f"arrival error, seeds {self.seeds[0]}-{self.seeds[-1]}" if self.seeds else "arrival error"
        plot_errors(self.runs, path, references={k: v[0] for k, v in PAPER_REPORTED.items()}, reference_label="paper (reported mean)", title=title)

    def write(self, outdir: str | Path) -> dict[str, Path]:
        """Write ``accuracy.md``, ``accuracy.json`` and ``accuracy.png`` into ``outdir``."""
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"markdown": out / "accuracy.md", "json": out / "accuracy.json", "plot": out / "accuracy.png"}
        paths["markdown"].write_text(self.markdown())
        paths["json"].write_text(json.dumps(self.to_dict(), indent=2))
        self.plot(paths["plot"])
        return paths


def run_benchmark(
    cases: Sequence[Case] = DEFAULT_CASES,
    seeds: Sequence[int] = (0, 1, 2),
    methods: Sequence[str] = ("paper", "ours"),
    *,
    executor: Executor | None = None,
    out_dir: str | Path | None = None,
    resume: bool = False,
    progress: bool = True,
) -> BenchResult:
    """Run every case x method x seed as a sweep (default: local processes, one per core) and summarise it.

    The rows go to ``out_dir/results.jsonl`` (a temporary folder when None); without
    ``resume`` an earlier results file there is replaced.
    """
    from vinum_bt.sweep.driver import run_sweep

    combinations = accuracy_combinations(cases, seeds, methods)
    with tempfile.TemporaryDirectory(prefix="vinum-accuracy-") as scratch:
        run = run_sweep(combinations, out_dir or scratch, executor or LocalExecutor(), resume=resume, overwrite=True, progress=progress, desc="accuracy")
    return BenchResult(run.rows, summarize(run.rows), list(seeds))
