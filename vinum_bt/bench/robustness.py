"""The robustness benchmark: vineyards nobody shipped, the paper's method against ours.

:data:`VARIANTS` derives generated vineyards from ``default_row`` (a 6-vine row, so a
run stays short): spacing from 0.5 to 1.2 m, bark shades from light brown through dark
to grey-brown, weathered grey and the grass's lichen grey, dense clutter, a line of stakes across the row and one
beside it, wooden posts the colour of bark (half a spacing from the vines beside them: a
trunk to any detector), 6 cm lateral jitter, uniform fog and fog patches (the simulator's ``fog``
faults: thick fog while the robot stands in a region), low light and missing vines. :func:`write_variants` writes them as scenario files
(:func:`vinum_bt.robot.sim.variants.write_variant`, validated like any scenario), and
the benchmark is a sweep (:mod:`vinum_bt.sweep`) over variant x method x seed with the
methods of :mod:`vinum_bt.bench.accuracy`. A variant may carry the layout knowledge a
vineyard config would give (``row_spacing`` for the stake line beside the row); both
methods get it.

:class:`RobustnessResult` tables, per variant and method: runs and their exit codes,
true vines visited of the total, false vines approached, suspected-missing vines,
*silent misses* (runs that missed a true vine and still exited 0: the one thing a
mission must never do), the arrival error's mean with its 95% interval, p95 and max,
and the mission time; and plots the error distributions and the share of vines visited.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vinum_bt.bench.accuracy import METHODS
from vinum_bt.sweep.executors import Executor, LocalExecutor
from vinum_bt.sweep.grid import Combination
from vinum_bt.sweep.results import RunRow
from vinum_bt.sweep.summary import bootstrap_mean_ci

__all__ = ["Variant", "VARIANTS", "write_variants", "robustness_combinations", "RobustnessResult", "run_robustness"]


@dataclass(frozen=True)
class Variant:
    """A generated vineyard: ``changes`` merged into ``default_row``, and what the mission is told about it."""

    name: str
    changes: dict[str, Any]
    params: dict[str, Any]
    what: str


_ROW = {"vines": 6}
VARIANTS: tuple[Variant, ...] = (
    Variant("baseline", {"rows": _ROW}, {}, "default_row, 6 vines"),
    Variant("spacing_0.5", {"rows": {**_ROW, "vine_spacing": 0.5}}, {}, "vines 0.5 m apart"),
    Variant("spacing_1.2", {"rows": {**_ROW, "vine_spacing": 1.2}}, {}, "vines 1.2 m apart"),
    Variant("bark_grey", {"rows": _ROW, "trunk": {"colour": [118, 104, 92], "colour_jitter": 12}}, {}, "grey-brown, low-saturation bark"),
    Variant("bark_dark", {"rows": _ROW, "trunk": {"colour": [72, 50, 32], "colour_jitter": 10}}, {}, "dark bark"),
    Variant("bark_greybrown", {"rows": _ROW, "trunk": {"colour": [112, 98, 86], "colour_jitter": 8}}, {}, "grey-brown bark, HSV S ~35 as rendered"),
    Variant("bark_ash", {"rows": _ROW, "trunk": {"colour": [128, 117, 104], "colour_jitter": 8}}, {}, "weathered bark, four fifths of the way to grey"),
    Variant("bark_lichen", {"rows": _ROW, "trunk": {"colour": [104, 108, 88], "colour_jitter": 8}}, {}, "grey bark with a green-yellow cast: the grass's hue"),
    Variant("bark_light", {"rows": _ROW, "trunk": {"colour": [140, 96, 52], "colour_jitter": 8}}, {}, "light, sunlit brown bark"),
    Variant("clutter_dense", {"rows": _ROW, "clutter": {"count": 8, "offset": [0.45, 1.2]}}, {}, "8 bark-coloured stakes off the row"),
    Variant("clutter_across", {"rows": _ROW, "clutter": {"at": [[1.6, 0.45], [1.6, 0.9], [1.6, 1.35], [1.6, 1.8], [1.6, -0.45]]}}, {}, "a stake line across the row"),
    Variant(
        "clutter_beside", {"rows": _ROW, "clutter": {"at": [[-0.8 + 1.1 * k, -0.5] for k in range(6)]}}, {"row_spacing": 0.8}, "a stake line 0.5 m beside the row (spacing known)"
    ),
    Variant("posts_wooden", {"rows": _ROW, "posts": {"every": 3, "colour": [105, 78, 45]}}, {}, "bark-brown wooden posts half a spacing from vines, mid-row and at both ends"),
    Variant(
        "posts_close",
        {"rows": {**_ROW, "vine_spacing": 0.5}, "posts": {"every": 3, "colour": [105, 78, 45]}},
        {},
        "the wooden posts in a 0.5 m row: a quarter metre from the vines beside them, inside the clustering window",
    ),
    Variant("jitter_6cm", {"rows": {**_ROW, "jitter": 0.06}}, {}, "6 cm lateral jitter"),
    Variant("fog", {"rows": _ROW, "weather": {"fog": {"density": 0.25, "dropout": 0.8}, "light": 0.8}}, {}, "uniform fog"),
    Variant(
        "fog_patches",
        {
            "rows": _ROW,
            "faults": [
                {"kind": "fog", "region": [0.4, -2.0, 1.6, 1.0], "density": 0.8, "dropout": 0.9},
                {"kind": "fog", "region": [2.4, -2.0, 3.4, 1.0], "density": 0.8, "dropout": 0.9},
            ],
        },
        {},
        "two thick fog patches the robot walks through",
    ),
    Variant("low_light", {"rows": _ROW, "weather": {"light": 0.45}}, {}, "light at 45%"),
    Variant("missing", {"rows": {**_ROW, "vines": 7, "missing": [3]}}, {}, "one dead vine: suspected missing, the run ends incomplete"),
)


def write_variants(folder: str | Path, variants: Sequence[Variant] = VARIANTS) -> dict[str, Path]:
    """Write each variant's scenario file into ``folder``; returns the paths by variant name."""
    from vinum_bt.robot.sim.variants import write_variant

    return {v.name: write_variant(Path(folder) / f"{v.name}.yaml", "default_row", {"description": f"default_row variant: {v.what}", **v.changes}) for v in variants}


def robustness_combinations(
    scenarios: dict[str, Path],
    seeds: Sequence[int],
    profile: str = "hyqreal",
    methods: Sequence[str] = ("paper", "ours"),
    variants: Sequence[Variant] = VARIANTS,
    *,
    max_time: float = 600.0,
) -> list[Combination]:
    """The benchmark's sweep: every variant x method x seed on ``profile``; the method is the sweep variant."""
    return [
        Combination(method, "vineyard_row", {**METHODS[method], **v.params}, str(scenarios[v.name]), profile, seed, max_time)
        for seed in seeds
        for v in variants
        for method in methods
    ]


COLUMNS = (
    "variant",
    "method",
    "runs",
    "exit 0/4/other",
    "visited",
    "false vines",
    "suspected missing",
    "silent misses",
    "mean (cm)",
    "95% CI (cm)",
    "p95 (cm)",
    "max (cm)",
    "time (s)",
)


def _cm(value: float) -> str:
    return "-" if math.isnan(value) else f"{100 * value:.1f}"


@dataclass
class RobustnessResult:
    """Every run's row, grouped per variant and method."""

    runs: list[RunRow]
    seeds: list[int]

    def groups(self) -> list[dict[str, Any]]:
        """One dict per variant and method, in run order: the table's numbers (metres, seconds)."""
        keys = list(dict.fromkeys((Path(r.scenario).stem, r.variant) for r in self.runs))
        out = []
        for variant, method in keys:
            rows = [r for r in self.runs if (Path(r.scenario).stem, r.variant) == (variant, method)]
            done = [r for r in rows if not r.failed]
            errors = [e for r in done for e in r.errors_m]
            low, high = bootstrap_mean_ci([r.errors_m for r in done])
            codes = [r.exit_code for r in done]
            out.append(
                {
                    "variant": variant,
                    "method": method,
                    "runs": len(rows),
                    "exit_0": codes.count(0),
                    "exit_4": codes.count(4),
                    "exit_other": len(rows) - codes.count(0) - codes.count(4),
                    "visited": sum(r.visited or 0 for r in done),
                    "total": sum(r.total or 0 for r in done),
                    "false_vines": sum(r.false_vines or 0 for r in done),
                    "suspected_missing": sum(r.suspected_missing or 0 for r in done),
                    "silent_misses": sum(1 for r in done if (r.visited or 0) < (r.total or 0) and r.exit_code == 0),
                    "mean_m": float(np.mean(errors)) if errors else math.nan,
                    "ci_low_m": low,
                    "ci_high_m": high,
                    "p95_m": float(np.percentile(errors, 95)) if errors else math.nan,
                    "max_m": float(np.max(errors)) if errors else math.nan,
                    "time_s": float(np.mean([r.mission_time_s for r in done if r.mission_time_s is not None])) if done else math.nan,
                }
            )
        return out

    def markdown(self) -> str:
        """The table as Markdown."""
        lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
        for g in self.groups():
            cells = [
                g["variant"],
                g["method"],
                str(g["runs"]),
                f"{g['exit_0']}/{g['exit_4']}/{g['exit_other']}",
                f"{g['visited']}/{g['total']}",
                str(g["false_vines"]),
                str(g["suspected_missing"]),
                str(g["silent_misses"]),
                _cm(g["mean_m"]),
                f"{_cm(g['ci_low_m'])}-{_cm(g['ci_high_m'])}",
                _cm(g["p95_m"]),
                _cm(g["max_m"]),
                "-" if math.isnan(g["time_s"]) else f"{g['time_s']:.0f}",
            ]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    def plot(self, path: str | Path) -> None:
        """Two panels per variant: the arrival errors (box plots) and the share of true vines visited, the methods side by side."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        groups = self.groups()
        variants = list(dict.fromkeys(g["variant"] for g in groups))
        methods = list(dict.fromkeys(g["method"] for g in groups))
        fig, (top, bottom) = plt.subplots(2, 1, figsize=(max(8.0, 1.1 * len(variants) * len(methods)), 7), sharex=True)
        width = 0.8 / max(1, len(methods))
        for m, method in enumerate(methods):
            at = [i + (m - (len(methods) - 1) / 2) * width for i in range(len(variants))]
            data = [[100 * e for r in self.runs if r.variant == method and Path(r.scenario).stem == v for e in r.errors_m] or [math.nan] for v in variants]
            box = top.boxplot(data, positions=at, widths=width * 0.9, patch_artist=True)
            for patch in box["boxes"]:
                patch.set_facecolor(f"C{m}")
                patch.set_alpha(0.6)
            share = [next((100 * g["visited"] / g["total"] if g["total"] else math.nan for g in groups if g["variant"] == v and g["method"] == method), math.nan) for v in variants]
            bottom.bar(at, share, width * 0.9, color=f"C{m}", alpha=0.7, label=method)
        top.axhline(10.0, color="k", ls="--", lw=1)
        top.set_ylabel("arrival error (cm)")
        top.set_title(f"robustness variants, seeds {self.seeds[0]}-{self.seeds[-1]} (dashed: the 10 cm p95 target)" if self.seeds else "robustness variants")
        bottom.set_ylabel("true vines visited (%)")
        bottom.set_ylim(0, 105)
        bottom.set_xticks(range(len(variants)))
        bottom.set_xticklabels(variants, rotation=30, ha="right")
        bottom.legend(fontsize="small")
        for ax in (top, bottom):
            ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)

    def write(self, outdir: str | Path) -> dict[str, Path]:
        """Write ``robustness.md``, ``robustness.json`` and ``robustness.png`` into ``outdir``."""
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"markdown": out / "robustness.md", "json": out / "robustness.json", "plot": out / "robustness.png"}
        paths["markdown"].write_text(self.markdown())
        clean = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in g.items()} for g in self.groups()]
        paths["json"].write_text(json.dumps({"seeds": self.seeds, "variants": [asdict(v) for v in VARIANTS], "rows": clean, "runs": [asdict(r) for r in self.runs]}, indent=2))
        self.plot(paths["plot"])
        return paths


def run_robustness(
    out_dir: str | Path,
    seeds: Sequence[int] = (0, 1),
    *,
    profile: str = "hyqreal",
    methods: Sequence[str] = ("paper", "ours"),
    variants: Sequence[Variant] = VARIANTS,
    executor: Executor | None = None,
    resume: bool = False,
    progress: bool = True,
) -> RobustnessResult:
    """Write the variants under ``out_dir/scenarios``, run every variant x method x seed as a sweep into ``out_dir``, and table it."""
    from vinum_bt.sweep.driver import run_sweep

    out = Path(out_dir)
    scenarios = write_variants(out / "scenarios", variants)
    combinations = robustness_combinations(scenarios, seeds, profile, methods, variants)
    run = run_sweep(combinations, out, executor or LocalExecutor(), resume=resume, overwrite=True, progress=progress, desc="robustness")
    return RobustnessResult(run.rows, list(seeds))
