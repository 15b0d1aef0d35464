"""A sweep's plots: the arrival-error distribution per variant, and each varied param's effect.

:func:`plot_errors` draws box plots of the first-visit arrival errors, one box per
variant side by side within each scenario / profile, with optional reference means
(the paper's reported figures) dashed. :func:`plot_effects` draws, for every param
the sweep varies, the pooled mean error with its 95% interval (bootstrap over runs)
against the param's value, one line per variant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from vinum_bt.sweep.results import RunRow
from vinum_bt.sweep.summary import bootstrap_mean_ci

__all__ = ["plot_errors", "plot_effects"]


def _pyplot():  # noqa: ANN202 - matplotlib's module
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_errors(
    rows: Sequence[RunRow], path: str | Path, *, references: Mapping[str, float] | None = None, reference_label: str = "reference mean", title: str = "arrival error"
) -> None:
    """Box plots of the arrival errors (cm) per scenario / profile, variants side by side; ``references``: a mean per profile."""
    plt = _pyplot()
    cases = list(dict.fromkeys((Path(r.scenario).stem, Path(r.profile).stem) for r in rows))
    labels = list(dict.fromkeys(r.label for r in rows))
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(cases) * max(2, len(labels))), 4.5))
    width = 0.8 / max(1, len(labels))
    for m, label in enumerate(labels):
        data = [[100 * e for r in rows if (Path(r.scenario).stem, Path(r.profile).stem) == case and r.label == label for e in r.errors_m] or [math.nan] for case in cases]
        positions = [i + (m - (len(labels) - 1) / 2) * width for i in range(len(cases))]
        box = ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True, showfliers=True)
        for patch in box["boxes"]:
            patch.set_facecolor(f"C{m % 10}")
            patch.set_alpha(0.6)
        ax.plot([], [], color=f"C{m % 10}", lw=8, alpha=0.6, label=label)
    shown = False
    for c, (_, profile) in enumerate(cases):
        if references and profile in references:
            ax.hlines(references[profile], c - 0.45, c + 0.45, colors="k", linestyles="dashed", lw=1)
            shown = True
    if shown:
        ax.plot([], [], "k--", lw=1, label=reference_label)
    ax.set_xticks(range(len(cases)))
    ax.set_xticklabels([f"{s}\n{p}" for s, p in cases])
    ax.set_ylabel("arm-base arrival error (cm)")
    ax.set_title(title)
    ax.legend(fontsize="small")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _sort_key(value: object) -> tuple[int, float, str]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (0, float(value), "")
    return (1, 0.0, str(value))


def plot_effects(rows: Sequence[RunRow], path: str | Path) -> bool:
    """One panel per varied param: mean error (cm) and its 95% interval against the value, a line per variant.

    Pools every other param, scenario, profile and seed. Returns False (and writes
    nothing) when the sweep varies no param.
    """
    params = list(dict.fromkeys(k for r in rows for k in r.varied))
    if not params:
        return False
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(params), figsize=(4.5 * len(params), 4.0), squeeze=False)
    variants = list(dict.fromkeys(r.variant for r in rows))
    for ax, name in zip(axes[0], params):
        values = sorted({r.varied[name] for r in rows if name in r.varied}, key=_sort_key)
        numeric = all(_sort_key(v)[0] == 0 for v in values)
        xs = [float(v) for v in values] if numeric else list(range(len(values)))
        for m, variant in enumerate(variants):
            means, lows, highs, at = [], [], [], []
            for x, value in zip(xs, values):
                runs = [[100 * e for e in r.errors_m] for r in rows if r.variant == variant and r.varied.get(name) == value and not r.failed]
                pooled = [e for run in runs for e in run]
                if not pooled:
                    continue
                mean = sum(pooled) / len(pooled)
                low, high = bootstrap_mean_ci(runs)
                means.append(mean)
                lows.append(mean - low if not math.isnan(low) else 0.0)
                highs.append(high - mean if not math.isnan(high) else 0.0)
                at.append(x)
            if at:
                ax.errorbar(at, means, yerr=[lows, highs], marker="o", capsize=3, color=f"C{m % 10}", label=variant)
        if not numeric:
            ax.set_xticks(xs)
            ax.set_xticklabels([str(v) for v in values])
        ax.set_xlabel(name)
        ax.set_ylabel("mean arrival error (cm), 95% CI")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("effect of each varied param (pooled over the rest)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True
