"""A bad sweep spec is refused before any run, with every problem at its file:line:col."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinum_bt.cli import main
from vinum_bt.sweep import expand, load_spec

SHORT = Path(__file__).parent / "fixtures" / "sweep" / "short.yaml"


def _refuse(tmp_path: Path, text: str, capsys) -> list[str]:
    spec = tmp_path / "spec.yaml"
    spec.write_text(text)
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert not (out / "results.jsonl").exists(), "nothing may run"
    return err


def test_an_unknown_param_is_positioned_with_the_closest_name(tmp_path, capsys):
    err = _refuse(tmp_path, "tree: vineyard_row\nscenarios: [default_row]\nparams:\n  residual_tolerence: [0.02, 0.03]\n", capsys)
    assert err == [f"{tmp_path / 'spec.yaml'}:4:3: error: unknown param 'residual_tolerence' for tree vineyard_row (hint: did you mean 'residual_tolerance'?)"]


def test_an_unknown_scenario_and_profile_are_positioned(tmp_path, capsys):
    err = _refuse(tmp_path, "tree: vineyard_row\nscenarios: [default_row, fgo]\nprofiles:\n  - hyqreal\n  - anymal\n", capsys)
    assert err[0].startswith(f"{tmp_path / 'spec.yaml'}:2:26: error: scenario: unknown scenario 'fgo' (hint: did you mean 'fog'?)")
    assert err[1].startswith(f"{tmp_path / 'spec.yaml'}:5:5: error: profile: unknown robot 'anymal'")


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("params:\n  min_views: []\n", "5:14", "param 'min_views' has an empty list"),
        ("params:\n  min_views: {range: [4, 2]}\n", "5:22", "param 'min_views': range [4, 2] is empty"),
        ("seeds: []\n", "4:8", "'seeds' is empty"),
        ("scenarios: []\n", "4:12", "'scenarios' is empty"),
    ],
)
def test_an_empty_grid_is_positioned(tmp_path, capsys, text, where, message):
    err = _refuse(tmp_path, "tree: vineyard_row\nprofiles: [hyqreal]\nmax_time: 60\n" + text, capsys)
    assert err[0].startswith(f"{tmp_path / 'spec.yaml'}:{where}: error: {message}"), err


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("params:\n  min_views: [1, two]\n", "3:18", "param 'min_views' takes a whole number (default 1), not 'two'"),
        ("params:\n  closed_loop: [true, 1]\n", "3:23", "param 'closed_loop' takes a bool (default True), not 1"),
        ("params:\n  residual_tolerance: {uniform: [low, 0.05]}\n", "3:33", "param 'residual_tolerance': uniform takes [low, high] numbers"),
        ("params:\n  row_method: [ransac, ransak]\n", "3:24", "param 'row_method' = 'ransak': the tree refuses it: port 'method' of FitRow takes one of"),
        ("variants:\n  a: {params: {nav_attempts: 2.5}}\n", "3:30", "param 'nav_attempts' takes a whole number (default 3), not 2.5"),
        ("variants:\n  a: {params: {nav_attempts: 2}}\nparams:\n  nav_attempts: [1, 3]\n", "5:3", "param 'nav_attempts' is varied here and fixed by variant 'a'"),
    ],
)
def test_a_value_of_the_wrong_type_or_refused_is_positioned(tmp_path, capsys, text, where, message):
    err = _refuse(tmp_path, "tree: vineyard_row\n" + text, capsys)
    assert err[0].startswith(f"{tmp_path / 'spec.yaml'}:{where}: error: {message}"), err


def test_every_problem_of_the_file_is_reported_at_once(tmp_path, capsys):
    err = _refuse(tmp_path, "tree: vineyard_row\nseed: 3\nscenarios: [nowhere]\nparams:\n  min_views: [x]\n", capsys)
    assert [line.split(": error: ")[0].rsplit(":", 2)[1:] for line in err] == [["2", "1"], ["3", "13"], ["5", "15"]]
    assert "unknown key 'seed' (hint: did you mean 'seeds'?)" in err[0]


def test_a_good_spec_expands_to_every_combination_seed_by_seed(tmp_path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        SHORT.read_text().replace("../bench/three_vines.yaml", str(SHORT.parent.parent / "bench" / "three_vines.yaml"))
        + "params:\n  residual_tolerance: {range: [0.02, 0.04, 0.01]}\n  look_ahead: {uniform: [1.5, 2.5]}\nsamples: 2\n"
    )
    combos = expand(load_spec(spec))
    assert len(combos) == 2 * 3 * 2 * 2  # seeds x tolerances x samples x variants
    assert [c.seed for c in combos] == [0] * 12 + [1] * 12
    assert sorted({c.params["residual_tolerance"] for c in combos}) == [0.02, 0.03, 0.04]
    assert len({c.key for c in combos}) == len(combos)
    assert [c.key for c in expand(load_spec(spec))] == [c.key for c in combos], "the same spec gives the same runs (random draws included)"
    assert set(combos[0].varied) == {"residual_tolerance", "look_ahead"}


def test_the_specs_in_docs_sweeps_md_load(tmp_path):
    import re

    example, params = re.findall(r"```yaml\n(.*?)```", (Path(__file__).parent.parent / "docs" / "sweeps.md").read_text(), re.S)
    (tmp_path / "compare.yaml").write_text(example)
    combos = expand(load_spec(tmp_path / "compare.yaml"))
    assert len(combos) == 120 and {c.variant for c in combos} == {"paper", "ours"}
    (tmp_path / "params.yaml").write_text("tree: vineyard_row\n" + params)
    combos = expand(load_spec(tmp_path / "params.yaml"))
    assert len(combos) == 2 * 3 * 3 * 8  # residual_tolerance x min_views x look_ahead x samples
    assert {c.params["nav_timeout"] for c in combos} == {60.0} and "nav_timeout" not in combos[0].varied
