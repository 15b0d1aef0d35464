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
to 1 cm). :func:`run_benchmark` runs every case x method
x seed (with a progress bar), pools the first-visit arrival errors of each case and
method, and returns a :class:`BenchResult` whose :meth:`~BenchResult.markdown` is one
table: mean, std and max arrival error, vines visited and skipped of the total, false
vines approached, mission time and the final residual the closed loop measured, plus
the paper's reported figures as reference rows. :meth:`~BenchResult.write` saves
``accuracy.md``, ``accuracy.json`` and ``accuracy.png`` (the error distributions).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Case", "RunScore", "Row", "BenchResult", "METHODS", "DEFAULT_CASES", "QUICK_CASES", "PAPER_REPORTED", "run_mission", "run_benchmark", "COLUMNS"]

METHODS: dict[str, dict[str, Any]] = {
    "paper": {"closed_loop": False, "row_method": "determinant", "trunk_point": "center", "segmenter": "bark"},
    "ours": {"closed_loop": True, "row_method": "ransac", "trunk_point": "lower_band", "segmenter": "bark_robust"},
}
"""Tree params of each method (a case's ``fixed`` and ``per_method`` params win)."""

PAPER_REPORTED = {"hyqreal": (21.5, 17.6, "field, HyQReal"), "aliengo": (3.4, 2.2, "lab, Aliengo")}
"""The paper's reported arrival error, mean and std in cm, per robot."""

COLUMNS = ("method", "scenario", "profile", "runs", "mean_cm", "std_cm", "max_cm", "visited", "skipped", "false_vines", "time_s", "residual_cm")
"""The columns of the table, in order."""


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
_LAB_METHODS = {"paper": {"trunk_point": "center"}, "ours": {"trunk_point": "sphere", "residual_tolerance": 0.01}}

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
    """Run ``case`` with ``method``'s params on the simulator with ``seed``; score it."""
    import py_trees

    from vinum_bt.resources import tree_path
    from vinum_bt.robot.sim import make_sim_robot
    from vinum_bt.runner.context import MissionContext
    from vinum_bt.runner.loop import Runner
    from vinum_bt.tree import build_tree, load_tree

    params = case.params(method)
    py_trees.blackboard.Blackboard.clear()
    started = time.perf_counter()
    robot = make_sim_robot(case.scenario, case.profile, seed=seed)
    try:
        context = MissionContext(robot=robot)
        residuals: list[float] = []
        context.events.subscribe(lambda e: residuals.append(float(e.data["residual_m"])) if e.kind == "mission" and e.name == "residual" and e.data.get("measured") else None)
        root = build_tree(load_tree(tree_path(case.tree), params=params), context)
        result = Runner(root, context, rate_hz=10.0, max_time=max_time).run()
        score = robot.score()
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    return RunScore(
        method, case.scenario, case.profile, seed, result.reason, list(score.errors_m), score.visited, score.total_vines,
        len(score.skipped), score.false_vines, score.duration, residuals, time.perf_counter() - started,
    )


@dataclass(frozen=True)
class Row:
    """One line of the table: a method on a case, pooled over seeds (cm, s)."""

    method: str
    scenario: str
    profile: str
    runs: int
    mean_cm: float
    std_cm: float
    max_cm: float
    visited: int
    total: int
    skipped: int
    false_vines: int
    time_s: float
    residual_cm: float

    def cells(self) -> list[str]:
        def cm(v: float) -> str:
            return "-" if math.isnan(v) else f"{v:.1f}"

        return [
            self.method, self.scenario, self.profile, str(self.runs), cm(self.mean_cm), cm(self.std_cm), cm(self.max_cm),
            f"{self.visited}/{self.total}", f"{self.skipped}/{self.total}", str(self.false_vines), cm(self.time_s), cm(self.residual_cm),
        ]


def _row(method: str, case: Case, runs: Sequence[RunScore]) -> Row:
    errors = 100.0 * np.array([e for r in runs for e in r.errors_m], float)
    residuals = 100.0 * np.array([e for r in runs for e in r.residuals_m], float)
    nan = math.nan
    return Row(
        method, Path(case.scenario).stem, Path(case.profile).stem, len(runs),
        float(errors.mean()) if errors.size else nan, float(errors.std()) if errors.size else nan, float(errors.max()) if errors.size else nan,
        sum(r.visited for r in runs), sum(r.total for r in runs), sum(r.skipped for r in runs), sum(r.false_vines for r in runs),
        float(np.mean([r.duration_s for r in runs])), float(residuals.mean()) if residuals.size else nan,
    )


@dataclass
class BenchResult:
    """Every run, and the table pooled per case and method."""

    runs: list[RunScore]
    rows: list[Row]
    seeds: list[int]

    def markdown(self) -> str:
        """The table as Markdown, with the paper's reported figures as reference rows."""
        head = ["method", "scenario", "profile", "runs", "mean (cm)", "std (cm)", "max (cm)", "visited", "skipped", "false vines", "time (s)", "residual (cm)"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r.cells()) + " |" for r in self.rows]
        for profile in sorted({r.profile for r in self.rows}):
            if profile in PAPER_REPORTED:
                mean, std, where = PAPER_REPORTED[profile]
                lines.append(f"| paper (reported) | {where} | {profile} | - | {mean:.1f} | {std:.1f} | - | - | - | - | - | - |")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict[str, Any]:
        return {
            "columns": list(COLUMNS),
            "seeds": self.seeds,
            "methods": METHODS,
            "paper_reported_cm": {k: {"mean": v[0], "std": v[1], "setting": v[2]} for k, v in PAPER_REPORTED.items()},
            "rows": [asdict(r) for r in self.rows],
            "runs": [asdict(r) for r in self.runs],
        }

    def plot(self, path: str | Path) -> None:
        """Box plots of the arrival errors per case, the methods side by side (PNG)."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        cases = list(dict.fromkeys((r.scenario, r.profile) for r in self.runs))
        methods = list(dict.fromkeys(r.method for r in self.runs))
        fig, ax = plt.subplots(figsize=(max(6.0, 2.2 * len(cases)), 4.5))
        width = 0.8 / max(1, len(methods))
        for m, method in enumerate(methods):
            data = [[100 * e for r in self.runs if (r.scenario, r.profile) == c and r.method == method for e in r.errors_m] or [math.nan] for c in cases]
            pos = [i + (m - (len(methods) - 1) / 2) * width for i in range(len(cases))]
            box = ax.boxplot(data, positions=pos, widths=width * 0.9, patch_artist=True, showfliers=True)
            for patch in box["boxes"]:
                patch.set_facecolor(f"C{m}")
                patch.set_alpha(0.6)
            ax.plot([], [], color=f"C{m}", lw=8, alpha=0.6, label=method)
        for c, (_, profile) in enumerate(cases):
            if Path(profile).stem in PAPER_REPORTED:
                mean = PAPER_REPORTED[Path(profile).stem][0]
                ax.hlines(mean, c - 0.45, c + 0.45, colors="k", linestyles="dashed", lw=1)
        ax.plot([], [], "k--", lw=1, label="paper (reported mean)")
        ax.set_xticks(range(len(cases)))
        ax.set_xticklabels([f"{Path(s).stem}\n{Path(p).stem}" for s, p in cases])
        ax.set_ylabel("arm-base arrival error (cm)")
        ax.set_title(f"arrival error, seeds {self.seeds[0]}-{self.seeds[-1]}" if self.seeds else "arrival error")
        ax.legend()
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)

    def write(self, outdir: str | Path) -> dict[str, Path]:
        """Write ``accuracy.md``, ``accuracy.json`` and ``accuracy.png`` into ``outdir``."""
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"markdown": out / "accuracy.md", "json": out / "accuracy.json", "plot": out / "accuracy.png"}
        paths["markdown"].write_text(self.markdown())
        paths["json"].write_text(json.dumps(self.to_dict(), indent=2, default=float))
        self.plot(paths["plot"])
        return paths


def run_benchmark(
    cases: Sequence[Case] = DEFAULT_CASES,
    seeds: Sequence[int] = (0, 1, 2),
    methods: Sequence[str] = ("paper", "ours"),
    *,
    progress: bool = True,
    on_run: Callable[[RunScore], None] | None = None,
) -> BenchResult:
    """Run every case x method x seed; pool the scores per case and method."""
    from tqdm import tqdm

    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        from vinum_bt.errors import VinumError

        raise VinumError(f"unknown benchmark method(s): {', '.join(unknown)}", hint=f"use: {', '.join(METHODS)}")
    jobs = [(case, method, seed) for case in cases for method in methods for seed in seeds]
    runs: list[RunScore] = []
    bar = tqdm(jobs, desc="accuracy", unit="run", disable=not progress)
    for case, method, seed in bar:
        bar.set_postfix_str(f"{case.label} {method} seed {seed}")
        score = run_mission(case, method, seed)
        runs.append(score)
        if on_run is not None:
            on_run(score)
    rows = [_row(method, case, [r for r in runs if (r.scenario, r.profile, r.method) == (case.scenario, case.profile, method)]) for case in cases for method in methods]
    return BenchResult(runs, rows, list(seeds))
