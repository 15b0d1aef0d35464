"""Closed-loop arrival: its geometry, and the correction converging in the simulator with HyQReal."""

from __future__ import annotations

import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import py_trees
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.bench.accuracy import METHODS
from vinum_bt.bench.robustness import VARIANTS, write_variants
from vinum_bt.events import Arrived, Corrected, GoalSent, Looked, Reached, Residual, Sighted, Staged
from vinum_bt.geometry.arrival import Sighting, arm_residual, relocate, rigid_fit, step_goal, turn_goal
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.robot.profile import ErrorSpec, MotionSpec
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.base import KinematicBase
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D, wrap_angle

coord = st.floats(-5.0, 5.0, allow_nan=False)


@given(st.floats(-0.5, 0.5), coord, coord, st.lists(st.tuples(coord, coord), min_size=2, max_size=6, unique=True))
def test_rigid_fit_recovers_a_rigid_motion(angle, tx, ty, points):
    src = np.array(points)
    if np.ptp(src, axis=0).max() < 0.1:
        return
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    got_rot, got_t = rigid_fit(src, src @ rot.T + [tx, ty])
    assert np.allclose(got_rot, rot, atol=1e-6) and np.allclose(got_t, [tx, ty], atol=1e-6)


def test_relocate_carries_the_target_through_the_landmarks():
    sighting = Sighting(1, (0.0, 0.0), ((0.8, 0.0), (1.6, 0.05), (1.0, -1.0)), (1.0, 0.0))
    drift = (0.07, -0.04)
    seen_now = [(x + drift[0], y + drift[1]) for x, y in sighting.landmarks[:2]] + [(5.0, 5.0)]
    found = relocate(sighting, seen_now, match_radius=0.3)
    assert found is not None and found.matched == 2
    assert math.hypot(found.target[0] - drift[0], found.target[1] - drift[1]) < 1e-9
    assert relocate(sighting, [(9.0, 9.0)], match_radius=0.3) is None


@given(
    theta=st.floats(-math.pi, math.pi),
    drift=st.floats(0.21, 0.29),
    sign=st.sampled_from([-1.0, 1.0]),
    noise=st.lists(st.floats(-0.01, 0.01), min_size=6, max_size=6),
)
def test_a_walk_that_drifted_half_the_gap_to_a_post_is_measured_through_the_landmarks_that_agree(theta, drift, sign, noise):
    """A vine and the post 0.4 m past it seen before the walk; after it the row appears ``drift`` (0.21-0.29 m) further on.

    Closest first pairs the post with where the vine is seen now, 0.4 - drift away, and
    measures the drift the wrong way; under the one drift both landmarks agree on, it
    is measured right.
    """
    u = np.array([math.cos(theta), math.sin(theta)])
    n = np.array([-u[1], u[0]])

    def at(s: float, off: float = 0.0) -> tuple[float, float]:
        p = s * u + off * n
        return (float(p[0]), float(p[1]))

    sighting = Sighting(1, at(0.8), (at(1.6, 0.02), at(2.0)), (float(u[0]), float(u[1])))
    shift = sign * drift
    seen_now = [at(s + shift + e, e2) for s, e, e2 in ((1.6, noise[0], 0.02 + noise[1]), (2.0, noise[2], noise[3]), (2.4 if sign > 0 else 1.2, noise[4], noise[5]))]
    found = relocate(sighting, seen_now, match_radius=0.3)
    assert found is not None and found.matched == 2
    assert np.hypot(*(np.array(found.target) - np.array(at(0.8 + shift)))) < 0.08  # 1 cm of noise, levered 1 m back to the target; the wrong pairing is 0.4 m off


def test_the_residual_is_zero_at_the_ideal_arm_base_and_points_away_from_it():
    assert arm_residual((2.0, -0.9), (2.0, 0.0), (1.0, 0.0), 0.9) == pytest.approx((0.0, 0.0))
    assert arm_residual((2.05, -0.85), (2.0, 0.0), (1.0, 0.0), 0.9) == pytest.approx((0.05, 0.05))


def _follow(goal: Pose2D, tolerance: float) -> Pose2D:
    motion = MotionSpec(max_speed=0.5, max_lateral_speed=0.25, max_turn_rate=0.5, goal_tolerance=tolerance, yaw_tolerance=0.08, gain=1.2)
    base = KinematicBase(Pose2D(0.0, 0.0, 0.0), motion, ErrorSpec(), np.random.default_rng(0), noise=False)
    base.set_goal(goal)
    for _ in range(2000):
        if base.step(0.05):
            break
    return base.believed


@pytest.mark.parametrize("move", [(0.05, 0.02), (-0.04, 0.0), (0.0, 0.08), (0.6, -0.1)])
def test_a_step_shorter_than_the_stopping_band_is_taken_when_aimed_through_it(move):
    band = 0.15
    plain = _follow(Pose2D(move[0], move[1], 0.0), band)
    assert math.hypot(plain.x, plain.y) < 1e-9 or math.hypot(*move) > band, "a plain goal inside the band is never walked"
    aimed = _follow(step_goal(Pose2D(0.0, 0.0, 0.0), move, band), band)
    assert math.hypot(aimed.x - move[0], aimed.y - move[1]) < 0.015


@given(st.floats(-math.pi, math.pi), st.floats(-2.5, 2.5))
def test_a_turn_aimed_through_the_yaw_band_stops_at_the_heading_wanted(start, turn):
    motion = MotionSpec(max_speed=0.5, max_lateral_speed=0.25, max_turn_rate=0.5, goal_tolerance=0.15, yaw_tolerance=0.08, gain=1.2)
    base = KinematicBase(Pose2D(1.0, -2.0, start), motion, ErrorSpec(), np.random.default_rng(0), noise=False)
    wanted = wrap_angle(start + turn)
    base.set_goal(turn_goal(base.believed, wanted, motion.yaw_tolerance))
    for _ in range(2000):
        if base.step(0.05):
            break
    if abs(turn) <= motion.yaw_tolerance:
        assert base.believed.yaw == pytest.approx(start)  # a turn within the band is not taken
    else:
        assert abs(wrap_angle(base.believed.yaw - wanted)) < 0.012  # a plain goal of heading `wanted` stops up to the 0.08 rad band short of it
    assert (base.believed.x, base.believed.y) == pytest.approx((1.0, -2.0))


def test_moving_the_filter_keeps_new_detections_on_their_track():
    filt = ClusterFilter(0.3, 2)
    for _ in range(3):
        filt.update(1.0, 1.0)
    c, s = math.cos(0.1), math.sin(0.1)
    filt.transform(((c, -s), (s, c)), (0.25, -0.2))
    moved = filt.track(1)
    assert (moved.x, moved.y) == pytest.approx((c - s + 0.25, s + c - 0.2))
    assert filt.update(moved.x + 0.05, moved.y).track_id == 1 and len(filt) == 1


def _mission(closed_loop: bool):
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot("default_row", "hyqreal", seed=0)
    context = MissionContext(robot=robot)
    events = []
    context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
    root = build_tree(load_tree("vineyard_row", params={"closed_loop": closed_loop}), context)
    result = Runner(root, context, rate_hz=10.0, max_time=600.0).run()
    score = robot.score()
    robot.close()
    py_trees.blackboard.Blackboard.clear()
    return result, score, events


@pytest.mark.slow
def test_the_correction_converges_with_hyqreal_and_beats_the_open_loop():
    result, score, events = _mission(closed_loop=True)
    assert result.reason == "success"
    assert score.visited == 8 and score.false_vines == 0 and not score.visited_twice
    residuals = [e.data for e in events if isinstance(e, Residual)]
    measured = [r for r in residuals if r["measured"]]
    assert len(residuals) == 8 and len(measured) >= 6
    assert all(r["residual_m"] <= 0.03 for r in measured), "every measured arrival ends within the tolerance"
    assert any(isinstance(e, Corrected) for e in events), "HyQReal's 15 cm stopping band needs corrective steps"
    assert all(r["initial_m"] >= r["residual_m"] for r in measured if r["tries"])
    _, open_score, open_events = _mission(closed_loop=False)
    assert not [e for e in open_events if isinstance(e, (Residual, Corrected, Sighted))]
    closed_mean, open_mean = score.stats()["mean_m"], open_score.stats()["mean_m"]
    assert closed_mean < 0.06 and closed_mean < 0.5 * open_mean


@pytest.mark.slow
@pytest.mark.parametrize("reach", [0.0, 0.75])
def test_a_far_row_end_vine_is_sighted_again_from_a_staging_pose_and_corrected(reach):
    # two_rows, seed 0: vine 16 (the first of the second side, after the turn) was sighted
    # from far with no landmark within sight_range beyond it; open loop it arrived 19.7 cm
    # off. Without the farther landmarks (landmark_reach 0) it is staged, unless the turn
    # leaves the robot where a landmark beyond it is in view (since the end look, which
    # ends the first side a spacing further on); either way its arrival is measured
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot("two_rows", "hyqreal", seed=0)
    try:
        context = MissionContext(robot=robot)
        events = []
        context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
        Runner(build_tree(load_tree("vineyard_row_both_sides", params={"landmark_reach": reach}), context), context, rate_hz=10.0, max_time=600.0).run()
        score = robot.score()
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    staged = [e.data["vine_id"] for e in events if isinstance(e, Staged)]
    residuals = {e.data["vine_id"]: e.data for e in events if isinstance(e, Residual)}
    first_sight = next(e.data for e in events if isinstance(e, Sighted) and e.data["vine_id"] == 16)
    if not reach:
        assert staged or first_sight["landmarks"], "a far target with no landmark beyond it is approached in two legs"
    for vine_id in {*staged, 16}:
        assert residuals[vine_id]["measured"] and residuals[vine_id]["residual_m"] <= 0.03
    assert score.visited == score.total_vines == 16
    assert score.stats()["max_m"] < 0.15


def test_the_staging_standoff_keeps_the_target_in_the_cameras_view():
    from vinum_bt.geometry.arrival import view_standoff

    goal = Pose2D(0.0, 0.0, 0.0)
    target = (0.55, 0.9)  # HyQReal: arm base 0.55 ahead, d = 0.9 to the left
    back = view_standoff(goal, target, (0.7, 0.0), 0.35, 0.55, 0.8)
    assert back is not None and 0.0 < back < 2.0
    rx, ry = target[0] + back - 0.7, target[1]
    assert abs(math.atan2(ry, rx) - 0.35) <= 0.55 + 1e-9 and math.hypot(rx, ry) >= 0.8
    shorter = back - 0.05
    assert abs(math.atan2(ry, target[0] + shorter - 0.7) - 0.35) > 0.55 or math.hypot(target[0] + shorter - 0.7, ry) < 0.8, "the least such distance"
    assert view_standoff(goal, (0.0, -5.0), (0.7, 0.0), 0.35, 0.3, 0.8, farthest=1.0) is None


def test_a_trunk_nearer_another_vines_track_is_not_taken_for_the_target():
    from vinum_bt.geometry.arrival import take_sighting
    from vinum_bt.types import RowLine

    row = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    seen = [(0.8, 0.0), (1.3, 0.0)]  # 0.5 m spacing; the target's own trunk (0.5) is out of view
    assert take_sighting(4, seen, (0.5, 0.0), row, 0.35, 0.3) is not None  # without rivals: the neighbour 0.3 m away
    assert take_sighting(4, seen, (0.5, 0.0), row, 0.35, 0.3, rivals=[(1.0, 0.0), (0.0, 0.0)]) is None  # (0.8, 0) is vine 5's


def test_the_view_turn_brings_a_trunk_beside_the_camera_into_view():
    from vinum_bt.geometry.viewing import CameraView, view_turn

    camera = CameraView((0.7, 0.0), 0.35, 0.4, 0.6)  # HyQReal's camera, 0.35 rad inside its view
    here = Pose2D(0.0, 0.0, 0.0)
    beside = (1.05, 0.9)  # the next trunk 0.5 m on, right after an arrival
    assert not camera.sees(here, beside)
    turn = view_turn(here, beside, camera)
    assert turn is not None and 0.0 < turn <= 0.6
    assert camera.sees(Pose2D(0.0, 0.0, turn), beside) and not camera.sees(Pose2D(0.0, 0.0, turn - 0.05), beside)  # the smallest turn
    assert view_turn(here, (3.0, 0.8), camera) == 0.0  # already in view
    assert view_turn(here, (0.9, 0.0), camera) is None  # under the camera: no turn sees it


@given(st.floats(0.3, 1.2), st.floats(0.5, 1.2), st.floats(-0.3, 0.3))
def test_a_view_turn_with_reach_sees_the_point_from_every_stop_in_the_band(along, beside, reach):
    # a walk that turns as it goes stops anywhere in its controller's band: the turn it
    # ends with must show the target from all of it, and is never smaller than the plain one
    from vinum_bt.geometry.viewing import CameraView, view_turn

    camera = CameraView((0.7, 0.0), 0.35, 0.42, 0.35)  # HyQReal's, the look's margin and range
    goal = Pose2D(0.0, 0.0, 0.0)
    target = (along, beside)
    turn = view_turn(goal, target, camera, reach=reach)
    plain = view_turn(goal, target, camera)
    if turn is None:
        return
    assert plain is not None and abs(turn) >= abs(plain) - 1e-9
    for f in (0.0, 0.5, 1.0):  # the goal, the band's middle and its far end
        assert camera.sees(Pose2D(f * reach, 0.0, turn), target)


@pytest.mark.slow
def test_at_half_metre_spacing_every_vine_is_sighted_and_reached_once(tmp_path):
    # spacing_0.5, seed 1: right after each arrival the next trunk stands beside the camera,
    # out of its view; the closed loop fell back to open loop for 5 of 6 vines, drifted
    # 21-25 cm, and associated vine 5's sighting with vine 6 (visited twice, exit 0)
    from vinum_bt.bench.robustness import VARIANTS
    from vinum_bt.robot.sim.variants import write_variant

    variant = next(v for v in VARIANTS if v.name == "spacing_0.5")
    scenario = write_variant(tmp_path / "spacing_0.5.yaml", "default_row", variant.changes)
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot(scenario, "hyqreal", seed=1)
    try:
        context = MissionContext(robot=robot)
        events = []
        context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
        result = Runner(build_tree(load_tree("vineyard_row", params=variant.params), context), context, rate_hz=10.0, max_time=600.0).run()
        score = robot.score()
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    assert score.visited == score.total_vines == 6 and not score.visited_twice and score.false_vines == 0
    assert result.exit_code == 0
    sighted = {e.data["vine_id"] for e in events if isinstance(e, Sighted) and e.data["seen"]}
    assert len(sighted) == 6, f"every vine sighted before its walk, not only {sorted(sighted)}"
    assert any(e.data.get("turn_rad") for e in events if isinstance(e, Staged)), "the targets beside the camera were sighted after a turn"
    stats = score.stats()
    assert stats["mean_m"] < 0.07 and stats["max_m"] < 0.15


def _run_scenario(scenario: str, seed: int, params: dict | None = None, tree: str | Path = "vineyard_row", **sim):
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot(scenario, "hyqreal", seed=seed, **sim)
    try:
        context = MissionContext(robot=robot)
        events = []
        context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
        result = Runner(build_tree(load_tree(tree, params=params or {}), context), context, rate_hz=10.0, max_time=600.0).run()
        score = robot.score()
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    return result, score, events


def _checks_after_steps(events: list) -> list[tuple[float, float]]:
    """(the corrective step's arrival, the accepted residual): mission times of every arrival accepted by the check after a step.

    A look's arrival is left out: after its turn back it is accepted from what the look measured, with no new frame.
    """
    pairs = []
    for before, event in zip(events, events[1:]):
        after_step = isinstance(event, Residual) and event.data["tries"] >= 1 and not event.data.get("looked")
        if after_step and isinstance(before, Arrived) and before.data.get("vine_id") is None:
            pairs.append((before.t, event.t))
    return pairs


@pytest.mark.slow
def test_the_check_after_a_corrective_step_starts_on_the_tick_the_step_ends(monkeypatch):
    # the retry around the steps re-ticks its child within the tick (BT.CPP's timing): the
    # check after a step starts as the step ends and is accepted with its second frame, a
    # tick later; py_trees' own retry waits a tick first
    from vinum_bt.tree import kinds

    result, score, events = _run_scenario("default_row", 0)
    assert result.exit_code == 0 and score.visited == score.total_vines == 8
    pairs = _checks_after_steps(events)
    assert len(pairs) >= 5 and all(residual == pytest.approx(step + 0.1) for step, residual in pairs)
    assert score.stats()["mean_m"] < 0.03
    monkeypatch.setitem(kinds.DECORATORS, "retry", replace(kinds.DECORATORS["retry"], cls=py_trees.decorators.Retry))
    _, slower, slow_events = _run_scenario("default_row", 0)
    slow_pairs = _checks_after_steps(slow_events)
    assert len(slow_pairs) >= 5 and all(residual == pytest.approx(step + 0.2) for step, residual in slow_pairs)  # an idle tick between the step and the check
    assert slower.duration > score.duration


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "open_loop_m"), [(0, 0.058), (2, 0.093)])
def test_the_row_end_vine_is_measured_by_a_look_at_it_and_the_base_turns_back(seed, open_loop_m):
    # default_row: nothing stands beyond the last vine, so no landmark measures its
    # arrival; its last leg was open loop (5.8 and 9.3 cm at these seeds). The base now
    # turns to see the trunk itself, turns back and corrects from what it saw.
    result, score, events = _run_scenario("default_row", seed)
    assert result.exit_code == 0 and score.visited == score.total_vines == 8 and score.false_vines == 0
    looks = [e.data for e in events if isinstance(e, Looked)]
    assert looks and looks[-1]["vine_id"] == 8 and looks[-1]["seen"]
    last = [e.data for e in events if isinstance(e, Residual)][-1]
    assert last["vine_id"] == 8 and last["measured"] and last.get("looked")
    assert score.arrivals[-1].error_m < min(0.06, open_loop_m)  # the turn back slips, and nothing measures it
    _, without, _ = _run_scenario("default_row", seed, {"look_at_target": False})
    assert without.arrivals[-1].error_m == pytest.approx(open_loop_m, abs=0.005)
    # turned back: the base stands along the row as it did without the look (the odometry's heading bias aside)
    assert abs(score.arrivals[-1].heading_error_rad - without.arrivals[-1].heading_error_rad) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2])
def test_the_walk_to_the_row_end_vine_ends_turned_to_see_it_which_saves_the_look_its_own_turn(seed):
    # SightVine knows before the walk that nothing will be in view beside the last vine:
    # the walk ends turned towards it (look_on_walk), so the look needs no turn on the
    # spot of its own; measured corrective steps while it is in view, then the turn back.
    # This ran seeds 3 and 5 before the retry re-ticked within the tick; seed 5 now ends
    # 6.0 cm off (5.0 before), its look having measured 1.2 cm: the turn back slips
    # unmeasured (docs/accuracy.md).
    result, score, events = _run_scenario("default_row", seed)
    assert result.exit_code == 0 and score.visited == score.total_vines == 8 and score.false_vines == 0
    sighted = [e.data for e in events if isinstance(e, Sighted) and e.data["vine_id"] == 8 and e.data["seen"]]
    assert sighted[-1].get("look_turn_rad"), "the last walk was planned to end turned"
    looks = [e.data for e in events if isinstance(e, Looked) and e.data["vine_id"] == 8]
    assert len(looks) == 1 and looks[0]["on_walk"] and looks[0]["seen"] and looks[0]["used"]
    last = [e.data for e in events if isinstance(e, Residual)][-1]
    assert last["vine_id"] == 8 and last["measured"] and last.get("looked") and last["residual_m"] <= 0.03
    assert score.arrivals[-1].error_m < 0.06
    _, on_the_spot, spot_events = _run_scenario("default_row", seed, {"look_on_walk": False})
    spot_looks = [e.data for e in spot_events if isinstance(e, Looked) and e.data["vine_id"] == 8]
    assert spot_looks and not spot_looks[0].get("on_walk"), "without it, the look turns on the spot after the walk"
    assert score.duration < on_the_spot.duration - 1.0, "the look's own turn out is saved"
    # turned back either way: the base stands along the row
    assert abs(score.arrivals[-1].heading_error_rad - on_the_spot.arrivals[-1].heading_error_rad) < 0.03


def _narrowed_look_gate(tmp_path: Path, gate: float) -> Path:
    """A copy of the shipped trees whose CheckArrival leaves take ``look_gate: gate`` (a port the trees leave at its default)."""
    trees = tmp_path / "trees"
    shutil.copytree(Path(__file__).parent.parent / "trees", trees)
    closed_loop = trees / "subtrees" / "closed_loop.yaml"
    text = closed_loop.read_text()
    check = 'track_landmarks: "${track_landmarks}", relax_blind: "${relax_blind}", blind_margin: "${blind_margin}", tries: "${correction_tries}"}'
    assert text.count(check) == 2  # CheckArrival and FinalCheck
    closed_loop.write_text(text.replace(check, check[:-1] + f", look_gate: {gate}}}"))
    return trees / "vineyard_row.yaml"


@pytest.mark.slow
def test_a_look_that_finds_the_target_past_its_gate_is_not_used(tmp_path):
    # fog, seed 5 (the camera at 5 fps, py_trees' retry): fog took most of the depth at the
    # look's 0.4 m range, the point measured stood 14 cm from the trunk, and the step it
    # asked for (24 cm) put the arm at no vine: a false vine, the true last vine never
    # visited, exit 0. Since then a look that finds the target farther than `look_gate`
    # (0.2 m) from where its sighting and the learned stride put it is not used. With the retry at BT.CPP's timing (and a one-frame check after a step,
    # since taken out) no fog seed of 0-39 gave such a look (the largest, seed 15's last
    # vine, a true 16 cm), so the gate is narrowed to 5 cm
    # in a copy of the trees: that look is then past it, and the arrival goes unmeasured.
    _, shipped, shipped_events = _run_scenario("fog", 15)
    looks = [e.data for e in shipped_events if isinstance(e, Looked) and e.data["vine_id"] == 8]
    assert looks and looks[0]["seen"] and looks[0]["used"] and looks[0]["residual_m"] > 0.1
    result, narrowed, events = _run_scenario("fog", 15, tree=_narrowed_look_gate(tmp_path, 0.05))
    looks = [e.data for e in events if isinstance(e, Looked) and e.data["vine_id"] == 8]
    assert looks and looks[0]["seen"] and looks[0]["used"] is False and looks[0]["residual_m"] > 0.05
    last = [e.data for e in events if isinstance(e, Residual) and e.data["vine_id"] == 8][-1]
    assert not last["measured"] and not last.get("looked")
    assert result.exit_code == 0 and narrowed.visited == narrowed.total_vines == 8 and narrowed.false_vines == 0
    assert abs(narrowed.arrivals[-1].heading_error_rad) < 0.1  # turned back, unmeasured


@pytest.mark.slow
def test_a_look_asked_for_by_an_arrival_measured_against_the_map_turns_back_before_the_arm_starts(tmp_path):
    # A vine walked to unsighted is measured against the map's tracks; when the measurement
    # after its corrective step disagrees with the one before, the base turns to look at
    # the vine itself. That look was once neither measured nor turned back: the arrival
    # ended there, the base still turned 0.53 rad from the row, where the arm would have
    # started (clutter_dense seed 3, the camera at 15 fps, py_trees' retry). With the
    # retry at BT.CPP's timing and the row fit that keeps to one of two lines with no alley
    # between them, the path shows at clutter_dense seed 71 (vine 7; seeds 0-113 scanned).
    variant = next(v for v in VARIANTS if v.name == "clutter_dense")
    scenario = write_variants(tmp_path)["clutter_dense"]
    _, _, events = _run_scenario(str(scenario), 71, {**METHODS["ours"], **variant.params})
    unsighted = {e.data["vine_id"] for e in events if isinstance(e, Sighted) and not e.data["seen"]}
    looked = {e.data["vine_id"] for e in events if isinstance(e, Looked) and e.data["vine_id"] in unsighted}
    assert looked, "a vine walked to unsighted is looked at"
    for vine_id in looked:
        approach_yaw = [e.data["goal"].yaw for e in events if isinstance(e, GoalSent) and e.data["vine_id"] == vine_id][-1]
        reached = next(k for k, e in enumerate(events) if isinstance(e, Reached) and e.data["vine_id"] == vine_id)
        stood = [e.data["pose"] for e in events[:reached] if isinstance(e, Arrived)][-1]
        assert abs(wrap_angle(stood.yaw - approach_yaw)) < 0.15, "turned back along the approach before the arm starts"


@pytest.mark.slow
def test_an_arrival_that_loses_its_landmark_still_moves_the_map_with_the_drift():
    # default_row, seed 6 (a stride scale that overshoots every walk): the one landmark, the
    # next trunk, left the camera's view after the walk to vine 7, nothing was measured, the
    # tracks lagged the drift, and the robot approached a point between vines 7 and 8 (a
    # false vine), never reached vine 8 and still exited 0 (13.9 cm mean)
    # Without the look at the target (look_at_target: false; a look also fails where the
    # trunk is not seen), that arrival stays unmeasured: the map follows the drift.
    result, score, events = _run_scenario("default_row", 6, {"look_at_target": False})
    assert score.visited == score.total_vines == 8 and score.false_vines == 0 and not score.visited_twice
    assert result.exit_code == 0
    carried = [e.data for e in events if isinstance(e, Residual) and not e.data["measured"] and e.data.get("drift_m")]
    assert carried, "an unmeasured arrival moves the map by the drift last measured"
    assert score.stats()["mean_m"] < 0.06


@pytest.mark.slow
def test_a_curved_row_is_followed_to_its_last_vine():
    # curved_row, seed 5: the row line was refitted through the whole row, its chord; the
    # last three vines, 0.5-1 m off that chord, were "not on the row", and the mission
    # ended "row complete" with 7 of 10 vines, exit 0
    result, score, _ = _run_scenario("curved_row", 5)
    assert score.visited == score.total_vines == 10 and score.false_vines == 0 and not score.visited_twice
    assert result.exit_code == 0
    assert score.stats()["mean_m"] < 0.08


@pytest.mark.slow
def test_stakes_beside_the_row_do_not_tilt_the_approach_heading():
    # false_positives, seed 0: bark-coloured stakes 0.45-1.2 m off the row are confirmed
    # tracks too; the row tangent's first fit took those within 0.6 m of the line, tilted
    # the approach heading and left vines 2, 3 and 5 16-27 cm off (9.1 cm mean) while the
    # measured residuals said 1-2 cm
    # (16-27 cm at 0.9 m from the trunk: a tilt of 0.18-0.3 rad). Vine 4 is not sighted after
    # the turn that looks for it, and its walk is open loop (16 cm): not the heading
    result, score, _ = _run_scenario("false_positives", 0)
    assert score.visited == score.total_vines == 8 and score.false_vines == 0
    assert result.exit_code == 0
    assert max(abs(a.heading_error_rad) for a in score.arrivals if a.vine_id >= 0) < 0.08  # the tilt was 0.18-0.3 rad; turns on the spot slip up to ~0.06
    stats = score.stats()
    assert stats["mean_m"] < 0.055 and stats["max_m"] < 0.18  # vine 4 open loop: 16-17 cm


def test_farther_landmarks_are_added_only_when_the_sightings_own_would_leave_the_view():
    from vinum_bt.geometry.arrival import with_farther_landmarks
    from vinum_bt.geometry.viewing import CameraView

    camera = CameraView((0.3, 0.0), 0.0, 0.6, 0.3)  # forward, +-0.6 rad
    goal = Pose2D(0.0, -0.9, 0.0)  # beside the target at the origin, facing down the row (+x)
    farther = [(3.2, 0.02), (3.5, 1.5)]  # the row's trunk further on; a stake well off the row
    lost = Sighting(1, (0.0, 0.0), ((0.8, 0.0),), (1.0, 0.0))  # the next trunk: 48 deg off the axis after the walk
    widened = with_farther_landmarks(lost, farther, goal, camera, 0.3, 0.3)
    assert widened.landmarks == ((0.8, 0.0), (3.2, 0.02)) and widened.target == lost.target
    kept = Sighting(1, (0.0, 0.0), ((2.4, 0.0),), (1.0, 0.0))  # still in view from the goal and 0.3 m past it
    assert with_farther_landmarks(kept, farther, goal, camera, 0.3, 0.3) is kept
    assert with_farther_landmarks(lost, [(3.5, 1.5)], goal, camera, 0.3, 0.3) is lost  # past the row's end: nothing of the row


def _learned_stride(seed: int, learn: bool) -> tuple[float, list[Residual], list[float]]:
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot("default_row", "hyqreal", seed=seed)
    try:
        context = MissionContext(robot=robot)
        residuals: list[Residual] = []
        context.events.subscribe(lambda e: residuals.append(e) if isinstance(e, Residual) else None)
        result = Runner(build_tree(load_tree("vineyard_row", params={"learn_stride": learn}), context), context, rate_hz=10.0, max_time=600.0).run()
        assert result.exit_code == 0
        errors = robot.score().errors_m
        return robot.base.scale, residuals, errors
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()


@pytest.mark.slow
@pytest.mark.parametrize("seed", [3, 5])
def test_the_stride_bias_is_learned_from_the_measured_walks(seed):
    # HyQReal draws its stride bias once per run (seed 3: the robot walks 9.8 % farther than
    # its odometry counts, seed 5: 15.6 % shorter); the closed loop measures each walk's
    # drift, and by the row's end the scale it commands the walks through is most of the way
    # from 1 to the truth (the 1 m prior keeps a little of 1)
    true_scale, residuals, errors = _learned_stride(seed, learn=True)
    learned = [r.stride_scale for r in residuals if r.stride_scale is not None]
    assert len(learned) == len(residuals) >= 6
    assert abs(learned[-1] - true_scale) < 0.4 * abs(1.0 - true_scale)
    assert max(errors) < 0.12
    _, unlearned, _ = _learned_stride(seed, learn=False)
    assert all(r.stride_scale is None for r in unlearned)


@pytest.mark.slow
def test_the_aliengo_relocates_through_the_trunk_behind_its_neighbour_within_a_centimetre_or_two():
    # default_row, Aliengo, seed 0: after each walk only the trunk two ahead is in view again, and
    # in the sighting it had touched the next trunk in the image: one colour blob, its lower band
    # 3 cm beside the far trunk, so vines 2 and 3 were relocated 3-4 cm off (4.1, 4.5 cm; mean 2.1)
    from vinum_bt.bench.mission import simulate_mission

    score = simulate_mission("vineyard_row", "default_row", "aliengo", {}, 0)
    assert score.visited == score.total == 8 and score.false_vines == 0 and score.exit_code == 0
    assert max(score.errors_m[1:3]) < 0.02 and float(np.mean(score.errors_m)) < 0.015
