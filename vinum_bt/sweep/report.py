"""What a sweep leaves in its output folder besides ``results.jsonl``: the tables and the plots.

:func:`write_report` writes ``summary.md`` (the table per variant, pooled over
scenarios, profiles and seeds, then per variant, scenario and profile),
``summary.json`` (both tables' numbers), ``errors.png`` (the error distribution per
variant) and ``effects.png`` (each varied param's effect; only when a param varies).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from vinum_bt.sweep.plot import plot_effects, plot_errors
from vinum_bt.sweep.results import RunRow
from vinum_bt.sweep.summary import markdown, summarize

__all__ = ["write_report", "summary_markdown"]


def summary_markdown(rows: Sequence[RunRow], title: str) -> str:
    """Both tables as one Markdown document."""
    return (
        f"# {title}\n\n## per variant (all scenarios, profiles and seeds)\n\n{markdown(summarize(rows, by_case=False))}\n"
        f"## per variant, scenario and profile\n\n{markdown(summarize(rows))}"
    )


def write_report(rows: Sequence[RunRow], out_dir: str | Path, title: str) -> dict[str, Path]:
    """Write the summary files into ``out_dir``; returns their paths by kind."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"markdown": out / "summary.md", "json": out / "summary.json", "errors": out / "errors.png"}
    paths["markdown"].write_text(summary_markdown(rows, title))
    paths["json"].write_text(
        json.dumps(
            {
                "title": title,
                "per_variant": [g.to_dict() for g in summarize(rows, by_case=False)],
                "per_case": [g.to_dict() for g in summarize(rows)],
            },
            indent=2,
        )
    )
    plot_errors(rows, paths["errors"], title=f"{title}: arrival error per variant")
    if plot_effects(rows, out / "effects.png"):
        paths["effects"] = out / "effects.png"
    return paths
