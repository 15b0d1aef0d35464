"""The mission trees end to end on the simulator: every vine visited, bad vines skipped, not fatal."""

from __future__ import annotations

import math

import pytest

from vinum_bt.events import Residual, RowFitted, RunEnded, Sighted, Skipped
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D

pytestmark = pytest.mark.slow  # whole missions


def _run(tree: str, robot, params: dict | None = None):
    context = MissionContext(robot=robot)
    events = []
    context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
    root = build_tree(load_tree(tree, params=params or {}), context)
    result = Runner(root, context, rate_hz=10.0, max_time=600.0).run()
    return result, events


@pytest.mark.parametrize(
    ("tree", "scenario", "profile", "vines", "error_cm"),
    [("vineyard_row", "default_row", "hyqreal", 8, 6.0), ("lab_red_balls", "lab_red_balls", "aliengo", 5, 8.0)],
)
def test_the_tree_visits_every_vine_and_ends_in_success(tree, scenario, profile, vines, error_cm):
    robot = make_sim_robot(scenario, profile, seed=0)
    result, events = _run(tree, robot)
    assert result.reason == "success"
    score = robot.score()
    assert score.total_vines == vines and score.visited == vines
    assert not score.visited_twice and not score.skipped and score.false_vines == 0
    assert score.stats()["mean_m"] * 100 < error_cm
    names = [e.name for e in events if not isinstance(e, RunEnded)]
    assert names[-1] == "row_complete"
    assert names.count("pruned") == vines
    assert "row_fitted" in names and "vine_confirmed" in names


def test_the_lab_tree_fits_its_row_where_the_papers_determinant_finds_no_line():
    # lab_red_balls, seed 7: the four balls seen from the start hold no line by eq. 2's
    # determinant test, and the lab tree (row_method: determinant until 2026-12-24) ended
    # in FAILURE after 0.2 s, 0 of 5 balls. It fits the row by RANSAC, as the vineyard trees do.
    from vinum_bt.bench.mission import simulate_mission

    shipped = simulate_mission("lab_red_balls", "lab_red_balls", "aliengo", {}, 7)
    assert shipped.exit_code == 0 and shipped.visited == shipped.total == 5 and shipped.false_vines == 0
    determinant = simulate_mission("lab_red_balls", "lab_red_balls", "aliengo", {"row_method": "determinant"}, 7)
    assert determinant.exit_code != 0 and determinant.visited == 0 and determinant.duration_s < 1.0


def test_the_papers_method_is_one_set_of_params_away():
    robot = make_sim_robot("default_row", "hyqreal", seed=0)
    paper = {"closed_loop": False, "row_method": "determinant", "segmenter": "bark", "trunk_point": "center"}
    result, events = _run("vineyard_row", robot, paper)
    assert result.reason == "success"
    assert robot.score().visited == 8
    assert not [e for e in events if isinstance(e, (Sighted, Residual))], "open loop: nothing is sighted or corrected"
    assert {e.data["method"] for e in events if isinstance(e, RowFitted)} == {"determinant"}


class _Unreachable:
    """The simulator, except that every goal near one point fails (a blocked vine)."""

    def __init__(self, robot, blocked: tuple[float, float], radius: float) -> None:
        self._robot = robot
        self.blocked = blocked
        self.radius = radius
        self.refused = 0

    def __getattr__(self, name):
        return getattr(self._robot, name)

    def navigate(self, goal: Pose2D):
        if math.hypot(goal.x - self.blocked[0], goal.y - self.blocked[1]) < self.radius:
            self.refused += 1
            task = ManualTask()
            task.finish(TaskStatus.FAILED, code=1, message="path blocked")
            return task
        return self._robot.navigate(goal)

    def advance(self, dt: float) -> None:
        self._robot.advance(dt)


def test_an_unreachable_vine_is_skipped_with_a_reason_the_row_goes_on_and_ends_incomplete():
    sim = make_sim_robot("default_row", "hyqreal", seed=0)
    trunk = sim.layout.targets[2].xy
    # the base goal of the third vine: d = 0.9 to the right of it, minus the 0.55 m arm mount.
    # Blocked within 0.3 m of it: the closed loop aims goals 15 cm (HyQReal's stopping band)
    # past the point wanted, so a wider disc would also block the neighbours' goals, 0.8 m away
    robot = _Unreachable(sim, (trunk[0] - 0.55, trunk[1] - 0.9), radius=0.3)
    result, events = _run("vineyard_row", robot, {"nav_attempts": 2})
    assert result.reason == "incomplete" and result.exit_code == 4  # the row went on, but it is not complete
    (headline,) = result.incomplete
    assert headline.startswith("ROW INCOMPLETE: 1 vine(s) skipped")
    assert robot.refused >= 4  # both attempts, a back-step and both again (once), then skipped
    skipped = [e for e in events if isinstance(e, Skipped)]
    assert len(skipped) == 1 and skipped[0].data["reason"] == "unreachable"
    assert [e.name for e in events].count("pruned") == 7  # the rest of the row was still worked
