"""The robustness benchmark's parts that need no mission: the generated variants and the table."""

from __future__ import annotations

import json
import math

from vinum_bt.bench.robustness import VARIANTS, RobustnessResult, robustness_combinations, write_variants
from vinum_bt.robot.sim.layout import make_layout
from vinum_bt.robot.sim.scenario import load_scenario
from vinum_bt.sweep.results import RunRow


def test_every_variant_is_a_valid_scenario_with_what_it_claims(tmp_path):
    paths = write_variants(tmp_path)
    assert set(paths) == {v.name for v in VARIANTS}
    scenarios = {name: load_scenario(path) for name, path in paths.items()}
    assert scenarios["spacing_0.5"].rows.vine_spacing == 0.5 and scenarios["jitter_6cm"].rows.jitter == 0.06
    assert scenarios["bark_grey"].trunk.colour == (118, 104, 92) and scenarios["low_light"].light == 0.45
    assert len(make_layout(scenarios["missing"]).targets) == 6
    assert scenarios["fog_patches"].description == "default_row variant: two thick fog patches the robot walks through"  # not default_row's "8 vines"
    across = make_layout(scenarios["clutter_across"]).stakes
    assert len(across) == 5 and {round(s.x, 2) for s in across} == {1.6}
    combos = robustness_combinations(paths, seeds=[0, 1])
    assert len(combos) == 2 * 2 * len(VARIANTS)
    beside = [c for c in combos if c.scenario == str(paths["clutter_beside"])]
    assert all(c.params["row_spacing"] == 0.8 for c in beside)  # the layout knowledge goes to both methods


def _row(variant: str, scenario: str, seed: int, exit_code: int, visited: int, errors: list[float], missing: int = 0) -> RunRow:
    outcome = {0: "success", 4: "incomplete"}.get(exit_code, "failure")
    return RunRow(
        f"{variant}-{scenario}-{seed}",
        variant,
        "vineyard_row",
        {},
        {},
        f"/x/{scenario}.yaml",
        "hyqreal",
        seed,
        outcome,
        exit_code=exit_code,
        total=6,
        visited=visited,
        skipped=6 - visited,
        false_vines=0,
        suspected_missing=missing,
        errors_m=errors,
        mission_time_s=60.0,
    )


def test_a_run_that_missed_a_vine_and_exited_0_is_a_silent_miss(tmp_path):
    runs = [
        _row("paper", "bark_grey", 0, 0, 5, [0.1] * 5),  # missed one, exit 0: silent
        _row("paper", "bark_grey", 1, 4, 5, [0.1] * 5, missing=1),  # missed one and said so
        _row("ours", "bark_grey", 0, 0, 6, [0.02] * 6),
        _row("ours", "bark_grey", 1, 0, 6, [0.04] * 6),
    ]
    result = RobustnessResult(runs, [0, 1])
    paper, ours = result.groups()
    assert (paper["method"], paper["silent_misses"], paper["exit_0"], paper["exit_4"], paper["suspected_missing"]) == ("paper", 1, 1, 1, 1)
    assert (ours["visited"], ours["total"], ours["silent_misses"]) == (12, 12, 0)
    assert math.isclose(ours["mean_m"], 0.03) and ours["ci_low_m"] <= 0.03 <= ours["ci_high_m"]
    paths = result.write(tmp_path)
    table = paths["markdown"].read_text()
    assert "| bark_grey | paper | 2 | 1/1/0 | 10/12 | 0 | 1 | 1 |" in table
    assert json.loads(paths["json"].read_text())["rows"][1]["silent_misses"] == 0
    assert paths["plot"].stat().st_size > 10_000
