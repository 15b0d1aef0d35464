"""An honest outcome: a row with vines left undone ends ``incomplete`` (exit 4) and names them;
arrivals are scored when a vine is reached, so inspection trees count.

Whole missions on short generated rows (4-5 vines) to keep them quick.
"""

from __future__ import annotations

import math

import pytest
from sim_truth import MissionEvents

from vinum_bt.bench.accuracy import METHODS
from vinum_bt.bench.robustness import VARIANTS, write_variants
from vinum_bt.events import PruneStarted, RowCompleted, RunEnded, SuspectedMissing
from vinum_bt.mission.ledger import Ledger, RowLedger
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.variants import write_variant
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import INCOMPLETE_EXIT, Runner
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import VineStatus

pytestmark = pytest.mark.slow  # whole missions


def _mission(
    scenario,
    params: dict | None = None,
    ledger: RowLedger | None = None,
    tree: str = "vineyard_row",
    seed: int = 0,
    truth: tuple[float, float] | None = None,
    in_map: dict | None = None,
):
    """Run ``tree``; with ``truth`` (a world point), ``in_map[id(event)]`` is that point in the map frame of each mission event's moment."""
    robot = make_sim_robot(scenario, "hyqreal", seed=seed)
    context = MissionContext(robot=robot)
    if ledger is not None:
        context.services["ledger"] = ledger
        context.events.subscribe(ledger)
    events = MissionEvents(robot, truth)
    context.events.subscribe(events)
    root = build_tree(load_tree(tree, params=params or {}), context)
    result = Runner(root, context, rate_hz=10.0, max_time=400.0).run()
    robot.close()
    return result, robot.score(), events


def test_an_inspection_pass_is_scored_at_each_arrival(tmp_path):
    row = write_variant(tmp_path / "short.yaml", "default_row", {"rows": {"vines": 4}})
    result, score, events = _mission(row, {"dwell": 2.0})
    assert result.reason == "success" and result.exit_code == 0
    assert not [e for e in events if isinstance(e, PruneStarted) and not e.data["dwell"]], "dwell: the arm never runs"
    assert score.visited == 4 and score.pruned == 0 and not score.visited_twice
    assert len(score.errors_m) == 4 and max(score.errors_m) < 0.12  # the last vine's 0.8 m leg has no landmark after it: open loop (11.5 cm)


def test_a_trunk_confirmed_twice_is_one_vine_and_the_row_is_complete():
    """default_row, seed 2: vine 6 is confirmed from the start (0.2 m off, from 4 m away) and again from close by.

    The mission prunes it once, from the close track; the far track is the same trunk, not
    a vine left unvisited, so all 8 pruned is a complete row (it ended 'incomplete', exit 4).
    """
    result, score, events = _mission("default_row", seed=2)
    assert score.pruned == 8 and not score.visited_twice and not score.false_vines
    (done,) = [e.data for e in events if isinstance(e, RowCompleted)]
    assert done["unvisited"] == [] and done["complete"], done["headline"]
    assert result.reason == "success" and result.exit_code == 0


def test_a_stake_beside_the_row_is_not_a_vine_left_unvisited_after_the_map_followed_the_drift():
    """false_positives, seed 5: every vine pruned, and the run ended 'incomplete' naming a stake.

    The closed loop had moved the tracks ~0.5 m with the drift it measured over the row,
    while the vines handled were judged where they stood when marked: the stake 0.8 m
    off the row line (in the tracks' frame) lay near the vines' stale polyline.
    """
    result, score, events = _mission("false_positives", seed=5)
    assert score.pruned == 8 and not score.false_vines
    (done,) = [e.data for e in events if isinstance(e, RowCompleted)]
    assert done["unvisited_on_row"] == [] and done["complete"], done["headline"]
    assert result.reason == "success" and result.exit_code == 0


def test_a_missing_vine_is_suspected_where_the_spacing_expects_it_and_the_row_is_incomplete(tmp_path):
    row = write_variant(tmp_path / "gap.yaml", "default_row", {"rows": {"vines": 5, "missing": [2]}})
    ledger = RowLedger(Ledger.open(tmp_path / "row.db", tree="vineyard_row", profile="hyqreal"))
    result, score, events = _mission(row, ledger=ledger, truth=(1.6, 0.0))  # vine 2 of a 0.8 m row
    assert result.reason == "incomplete" and result.exit_code == INCOMPLETE_EXIT == 4
    assert score.visited == 4
    (headline,) = result.incomplete
    assert headline.startswith("ROW INCOMPLETE: 1 vine(s) suspected missing")
    (missing,) = [e for e in events if isinstance(e, SuspectedMissing)]
    expected = events.truth_at(missing)  # where the dead vine stands, in the map frame the mission works in then
    assert math.hypot(missing.data["x"] - expected[0], missing.data["y"] - expected[1]) < 0.15
    records = [r for r in ledger.ledger.records() if r.status is VineStatus.MISSING]
    assert len(records) == 1 and math.hypot(records[0].x - expected[0], records[0].y - expected[1]) < 0.15
    ended = [e for e in events if isinstance(e, RunEnded)][-1]
    assert ended.data["incomplete"] == [headline]


def test_a_tree_author_sets_what_counts_as_complete(tmp_path):
    row = write_variant(tmp_path / "gap.yaml", "default_row", {"rows": {"vines": 5, "missing": [2]}})
    result, _, events = _mission(row, {"max_missing": 1})
    assert result.reason == "success" and result.exit_code == 0
    (done,) = [e.data for e in events if isinstance(e, RowCompleted)]
    assert done["complete"] and len(done["missing"]) == 1


def test_vines_left_where_a_row_bends_away_from_a_straight_line_make_it_incomplete():
    """curved_row, seed 5, the whole-row straight line (``row_window: 0``, the paper's line).

    Vines 9 and 10 stand 0.5-1 m off the row's chord, so they were "not on the row": the
    mission walked on, found nothing ahead and ended "row complete" with 8 of 10, exit 0.
    They continue the curve through the vines handled, so the row is incomplete and names them.
    (The end look, a relaxed look one spacing past the last vine, now finds them and all 10
    are visited; without it, RowComplete's judgement is what stands between them and exit 0.)
    """
    result, score, events = _mission("curved_row", {"row_window": 0.0, "end_look": False}, seed=5)
    assert score.visited < score.total_vines
    (done,) = [e.data for e in events if isinstance(e, RowCompleted)]
    assert not done["complete"] and done["unvisited_on_row"], done["headline"]
    assert result.reason == "incomplete" and result.exit_code == INCOMPLETE_EXIT
    assert all(str(track) in done["headline"] for track in done["unvisited_on_row"])


def test_a_stake_handled_as_a_vine_level_with_another_makes_the_row_incomplete(tmp_path):
    """clutter_dense seed 75: stakes between the robot and the row tilted the row line onto two of them.

    Two vines were never visited and three stakes were handled in their stead, one of
    them 8 cm along the row from the last true vine: 4/6, 3 false vines, exit 0. Two
    vines handled nearer each other along the row than a third of its spacing are not
    both vines, and the row now ends incomplete, naming them.
    """
    variant = next(v for v in VARIANTS if v.name == "clutter_dense")
    result, score, events = _mission(write_variants(tmp_path)["clutter_dense"], {**METHODS["ours"], **variant.params}, seed=75)
    assert score.visited < score.total_vines and score.false_vines  # what the row line did
    (done,) = [e.data for e in events if isinstance(e, RowCompleted)]
    assert done["crowded"] and not done["complete"]
    assert result.exit_code == INCOMPLETE_EXIT and result.reason == "incomplete"
    (headline,) = result.incomplete
    a, b = done["crowded"][0]
    assert f"vines {a} and {b} were handled less than 0.33 spacings apart" in headline
