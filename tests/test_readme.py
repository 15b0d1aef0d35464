"""README.md stays true: its example tree runs, and CI runs exactly its test command."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree

REPO = Path(__file__).resolve().parent.parent
README = (REPO / "README.md").read_text()


def _blocks(language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", README, re.S)


@pytest.mark.slow
def test_the_example_tree_visits_three_vines_on_the_simulator(tmp_path) -> None:
    (example,) = _blocks("yaml")
    path = tmp_path / "three_vines.yaml"
    path.write_text(example)
    spec = load_tree(path)
    with make_sim_robot("default_row", "hyqreal", seed=0) as robot:
        context = MissionContext(robot=robot)
        result = Runner(build_tree(spec, context), context).run()
        score = robot.score().to_dict()
    assert result.reason == "success"
    assert score["visited"] == 3 and score["false_vines"] == 0


def test_ci_runs_the_readme_commands() -> None:
    setup, tests = _blocks("bash")[:2]
    ci = (REPO / ".ci" / "run").read_text()
    assert tests.strip() in ci.splitlines()
    install = setup.split("&&")[2].strip()  # python -m pip install ".[...]"
    assert install in ci
    assert "vinum run" in setup
