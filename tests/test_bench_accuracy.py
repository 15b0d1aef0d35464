"""The accuracy benchmark on a small configuration: both methods run as a sweep, the table has the promised columns."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vinum_bt.bench.accuracy import Case, run_benchmark
from vinum_bt.cli import main
from vinum_bt.sweep import LocalExecutor
from vinum_bt.sweep.summary import HEADER, Group

pytestmark = pytest.mark.slow  # whole missions (a two-run sweep)

THREE_VINES = str(Path(__file__).parent / "fixtures" / "bench" / "three_vines.yaml")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("accuracy")
    return run_benchmark([Case("vineyard_row", THREE_VINES, "hyqreal")], seeds=[0], executor=LocalExecutor(2), out_dir=out, progress=False)


def test_both_methods_run_on_the_same_case_and_seed(result):
    assert [(r.variant, r.seed) for r in result.runs] == [("paper", 0), ("ours", 0)]
    for run in result.runs:
        assert run.outcome == "success" and run.exit_code == 0
        assert run.total == 3 and run.visited == 3 and run.false_vines == 0
    paper, ours = result.runs
    assert not paper.residuals_m, "the paper's open loop measures no residual"
    assert ours.residuals_m, "the closed loop reports its final residuals"


def test_the_table_is_the_sweep_summary_with_the_paper_row(result, tmp_path):
    md = result.markdown().splitlines()
    assert md[0] == "| " + " | ".join(HEADER) + " |"
    assert md[0].startswith("| variant | scenario | profile | runs | success | mean (cm) | 95% CI (cm) |")
    body = [line for line in md[2:] if line]
    assert [line.split(" | ")[0] for line in body] == ["| paper", "| ours", "| paper (reported)"]
    assert "21.5 | - | 17.6" in body[-1]
    assert all(line.count("|") == len(HEADER) + 1 for line in body)
    paths = result.write(tmp_path)
    data = json.loads(paths["json"].read_text())
    assert data["columns"] == list(HEADER)
    assert [set(row) for row in data["rows"]] == [set(Group.__dataclass_fields__)] * 2
    assert paths["plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert paths["markdown"].read_text() == result.markdown()


def test_the_command_refuses_a_bad_seed_count(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "accuracy", "--seeds", "0"])
    assert exc.value.code == 2
    assert "--seeds" in capsys.readouterr().err
