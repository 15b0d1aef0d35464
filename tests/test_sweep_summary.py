"""The sweep's table and plots from result rows: pooled per variant, intervals over runs, failures counted."""

from __future__ import annotations

import math

from vinum_bt.sweep.report import write_report
from vinum_bt.sweep.results import RunRow
from vinum_bt.sweep.summary import HEADER, markdown, summarize, wilson_ci


def _row(variant: str, seed: int, errors_cm: list[float], *, scenario: str = "default_row", outcome: str = "success", **varied) -> RunRow:
    errors = [e / 100 for e in errors_cm]
    return RunRow(
        f"{variant}{seed}{scenario}{varied}",
        variant,
        "vineyard_row",
        dict(varied),
        dict(varied),
        scenario,
        "hyqreal",
        seed,
        outcome,
        exit_code=None if outcome in ("error", "lost") else 0,
        total=3,
        visited=len(errors),
        skipped=3 - len(errors),
        false_vines=0,
        errors_m=errors,
        mission_time_s=30.0,
        wall_s=2.0,
    )


def test_the_interval_resamples_runs_not_vines():
    # Two runs, each with a tight cluster of errors: the seeds disagree, so the interval spans both runs' means.
    (group,) = summarize([_row("ours", 0, [1.0, 1.0, 1.0]), _row("ours", 1, [3.0, 3.0, 3.0])])
    assert group.mean_cm == 2.0
    assert (group.ci_low_cm, group.ci_high_cm) == (1.0, 3.0)
    (single,) = summarize([_row("ours", 0, [1.0, 2.0, 3.0])])
    assert math.isnan(single.ci_low_cm), "one run gives no interval"
    assert single.cells()[6] == "-"


def test_variants_pool_over_scenarios_and_failed_runs_count_against_success():
    rows = [_row("paper", 0, [20.0, 22.0]), _row("paper", 0, [30.0], scenario="fog"), _row("ours", 0, [2.0, 3.0]), _row("ours", 0, [], scenario="fog", outcome="lost")]
    per_variant = summarize(rows, by_case=False)
    assert [(g.variant, g.scenario, g.runs, g.succeeded, g.failed) for g in per_variant] == [("paper", "all", 2, 2, 0), ("ours", "all", 2, 1, 1)]
    assert per_variant[0].mean_cm == 24.0 and per_variant[0].visited == 3 and per_variant[0].total == 6
    assert per_variant[1].cells()[4] == "1/2 (1 failed)"
    assert [(g.variant, g.scenario) for g in summarize(rows)] == [("paper", "default_row"), ("paper", "fog"), ("ours", "default_row"), ("ours", "fog")]
    table = markdown(per_variant, [{"variant": "paper (reported)", "mean (cm)": "21.5"}]).splitlines()
    assert table[0] == "| " + " | ".join(HEADER) + " |"
    assert table[-1] == "| paper (reported) | - | - | - | - | 21.5 | " + " | ".join(["-"] * (len(HEADER) - 6)) + " |"


def test_varied_params_label_the_variants_and_get_an_effect_plot(tmp_path):
    rows = [_row("ours", s, [t * 100 + s], residual_tolerance=t) for t in (0.02, 0.03) for s in range(3)]
    assert [g.variant for g in summarize(rows)] == ["ours residual_tolerance=0.02", "ours residual_tolerance=0.03"]
    paths = write_report(rows, tmp_path, "tolerance")
    assert set(paths) == {"markdown", "json", "errors", "effects"}
    for kind in ("errors", "effects"):
        assert paths[kind].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "| ours residual_tolerance=0.02 | all | all | 3 | 3/3 | 3.0 |" in paths["markdown"].read_text()
    assert "effects" not in write_report([_row("ours", 0, [1.0])], tmp_path / "plain", "no param varies")


def test_wilson_interval():
    low, high = wilson_ci(10, 10)
    assert high == 1.0 and 0.69 < low < 0.73
    assert all(math.isnan(v) for v in wilson_ci(0, 0))
