"""A sweep's table: runs pooled per variant (and per scenario and profile), with 95% confidence intervals.

:func:`summarize` pools the rows of each group: the first-visit arrival errors of
all its runs (mean, std, 95th percentile, max, in cm), the vines visited and skipped
of the total, false vines approached, mean mission time and the closed loop's final
residual. The mean error's 95% confidence interval is a bootstrap over *runs*
(2000 resamples, seeded): the vines of one run share its drift and its row fit, so
resampling vines would claim more certainty than the seeds give. Success is the
share of runs that ended in success, with a Wilson 95% interval. :func:`markdown`
prints the table; ``vinum sweep`` and ``vinum bench accuracy`` both use it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vinum_bt.sweep.results import RunRow

__all__ = ["Group", "summarize", "markdown", "HEADER", "bootstrap_mean_ci", "wilson_ci"]

HEADER = (
    "variant",
    "scenario",
    "profile",
    "runs",
    "success",
    "mean (cm)",
    "95% CI (cm)",
    "std (cm)",
    "p95 (cm)",
    "max (cm)",
    "visited",
    "skipped",
    "false vines",
    "time (s)",
    "residual (cm)",
)
"""The table's columns, in order."""

ALL = "all"
_RESAMPLES = 2000


def bootstrap_mean_ci(per_run: Sequence[Sequence[float]], *, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """The pooled mean's confidence interval, resampling whole runs; NaNs with fewer than two runs with errors."""
    sums = np.array([float(np.sum(r)) for r in per_run])
    counts = np.array([len(r) for r in per_run], float)
    if len(per_run) < 2 or np.count_nonzero(counts) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(per_run), size=(_RESAMPLES, len(per_run)))
    n = counts[picks].sum(axis=1)
    means = np.divide(sums[picks].sum(axis=1), n, out=np.full(_RESAMPLES, np.nan), where=n > 0)
    tail = 100 * (1 - level) / 2
    low, high = np.nanpercentile(means, [tail, 100 - tail])
    return float(low), float(high)


def wilson_ci(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion (NaNs for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Group:
    """One line of the table (errors in cm, times in s; NaN where there is nothing to pool)."""

    variant: str
    scenario: str
    profile: str
    runs: int
    succeeded: int
    failed: int  # runs without a mission result (error, lost)
    success_low: float
    success_high: float
    mean_cm: float
    ci_low_cm: float
    ci_high_cm: float
    std_cm: float
    p95_cm: float
    max_cm: float
    visited: int
    total: int
    skipped: int
    false_vines: int
    time_s: float
    residual_cm: float
    wall_s: float

    def cells(self) -> list[str]:
        def num(v: float) -> str:
            return "-" if math.isnan(v) else f"{v:.1f}"

        ci = "-" if math.isnan(self.ci_low_cm) else f"{self.ci_low_cm:.1f}-{self.ci_high_cm:.1f}"
        success = f"{self.succeeded}/{self.runs}" + (f" ({self.failed} failed)" if self.failed else "")
        return [
            self.variant,
            self.scenario,
            self.profile,
            str(self.runs),
            success,
            num(self.mean_cm),
            ci,
            num(self.std_cm),
            num(self.p95_cm),
            num(self.max_cm),
            f"{self.visited}/{self.total}",
            f"{self.skipped}/{self.total}",
            str(self.false_vines),
            num(self.time_s),
            num(self.residual_cm),
        ]

    def to_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}


def _group(variant: str, scenario: str, profile: str, rows: Sequence[RunRow]) -> Group:
    ran = [r for r in rows if not r.failed]
    errors = 100.0 * np.array([e for r in ran for e in r.errors_m], float)
    residuals = 100.0 * np.array([e for r in ran for e in r.residuals_m], float)
    low, high = bootstrap_mean_ci([[100.0 * e for e in r.errors_m] for r in ran])
    succeeded = sum(r.outcome == "success" for r in rows)
    s_low, s_high = wilson_ci(succeeded, len(rows))
    nan = math.nan

    def stat(values: np.ndarray, fn: Any) -> float:
        return float(fn(values)) if values.size else nan

    return Group(
        variant,
        scenario,
        profile,
        len(rows),
        succeeded,
        len(rows) - len(ran),
        s_low,
        s_high,
        stat(errors, np.mean),
        low,
        high,
        stat(errors, np.std),
        stat(errors, lambda e: np.percentile(e, 95)),
        stat(errors, np.max),
        sum(r.visited or 0 for r in ran),
        sum(r.total or 0 for r in ran),
        sum(r.skipped or 0 for r in ran),
        sum(r.false_vines or 0 for r in ran),
        float(np.mean([r.mission_time_s for r in ran])) if ran else nan,
        stat(residuals, np.mean),
        float(np.mean([r.wall_s for r in ran])) if ran else nan,
    )


def summarize(rows: Sequence[RunRow], *, by_case: bool = True) -> list[Group]:
    """One group per variant label (and per scenario and profile when ``by_case``), in the rows' order."""
    keys: dict[tuple[str, str, str], list[RunRow]] = {}
    for r in rows:
        key = (r.label, Path(r.scenario).stem, Path(r.profile).stem) if by_case else (r.label, ALL, ALL)
        keys.setdefault(key, []).append(r)
    return [_group(*key, group) for key, group in keys.items()]


def markdown(groups: Sequence[Group], references: Sequence[Mapping[str, str]] = ()) -> str:
    """The table as Markdown; each of ``references`` is one more line, its cells by column name ('-' for the rest)."""
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(g.cells()) + " |" for g in groups]
    lines += ["| " + " | ".join(ref.get(column, "-") for column in HEADER) + " |" for ref in references]
    return "\n".join(lines) + "\n"
