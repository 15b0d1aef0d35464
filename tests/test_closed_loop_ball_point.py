"""The lab balls' point: the ``sphere`` trunk point finds a ball's centre even where the image edge cuts it.

This was the cause of our method losing to the paper's on the lab balls: right after a
prune, the next ball sits in the bottom corner of the Aliengo's camera, cut off, and
the centroid of the part seen is centimetres from the ball's centre.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.perception import trunk_point
from vinum_bt.perception.deproject import deproject
from vinum_bt.perception.depth import ReliableDepth
from vinum_bt.perception.pipeline import make_detector
from vinum_bt.perception.trunk_point import fit_cone, trunk_pixel
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.types import Pose2D

sys.path.insert(0, str(Path(__file__).parent / "fixtures" / "perception"))
from scenes import Scene, render  # noqa: E402


@given(st.floats(-0.6, 0.6), st.floats(-0.4, 0.4), st.floats(0.02, 0.3))
def test_fit_cone_recovers_axis_and_half_angle(yaw, pitch, half_angle):
    axis = np.array([math.sin(yaw) * math.cos(pitch), math.sin(pitch), math.cos(yaw) * math.cos(pitch)])
    side = np.cross(axis, [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    up = np.cross(axis, side)
    t = np.linspace(0.0, math.pi, 12)  # half the outline: a cut-off ball
    rays = math.cos(half_angle) * axis + math.sin(half_angle) * (np.outer(np.cos(t), side) + np.outer(np.sin(t), up))
    got_axis, got_angle = fit_cone(rays)
    assert np.allclose(got_axis, axis, atol=1e-6) and math.isclose(got_angle, half_angle, abs_tol=1e-6)


def _errors(trunk_point: str, x0: float) -> list[tuple[float, bool]]:
    """(distance to the true ball centre, mask cut by the image bottom) per ball detected from ``(x0, -0.55)``."""
    robot = make_sim_robot("lab_red_balls", "aliengo", seed=0, noise=False)
    try:
        detector = make_detector("red_balls", trunk_point)
        robot.base.true = robot.base.believed = Pose2D(x0, -0.55, 0.0)
        frame = robot.camera.capture(robot.base.true, robot.base.believed, 0.0)
        balls = [(o.x, o.y) for o in robot.layout.targets]
        instances = detector.segmenter.segment(frame.rgb)
        out = []
        for instance, found in zip(instances, detector.locate(frame, instances)):
            out.append((min(math.hypot(found.x - x, found.y - y) for x, y in balls), instance.box[3] >= frame.shape[0]))
        return out
    finally:
        robot.close()


def test_sphere_point_finds_a_ball_cut_by_the_image_edge():
    # standing beside a ball, as after a prune: the next one is cut by the image bottom
    sphere, centre = _errors("sphere", 0.8), _errors("center", 0.8)
    assert any(cut for _, cut in sphere)
    assert all(error < 0.006 for error, _ in sphere)
    assert max(error for error, cut in centre if cut) > 0.02  # the paper's point on the same ball


def test_a_sliver_of_a_ball_at_the_image_edge_gives_no_point_a_larger_cap_its_centre():
    # a ball rolling into the bottom of the view: the outline of its first sliver is a
    # short arc, and the cone through it put the centre 5-8 cm off (the lab balls, seed
    # 7, at 15 fps: a check measured the arm 4.7 cm off where it stood 0.1 cm off)
    radius, found, dropped = 0.05, [], []
    for x in np.arange(0.76, 0.90, 0.01):
        frame = render(Scene(balls=[(float(x), 0.0, radius)]))
        mask = frame.segmentation == 100
        rows, cols = np.nonzero(mask)
        assert rows.max() == frame.shape[0] - 1, "the image bottom cuts the ball"
        box = (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))
        point = trunk_pixel("sphere", mask, frame.depth, ReliableDepth(frame.depth), box=box, intrinsics=frame.K)
        if not math.isfinite(point.depth):
            dropped.append(x)
            continue
        centre = deproject(np.array([[point.u, point.v]]), np.array([point.depth]), frame.K, frame.distortion)[0]
        found.append(float(np.linalg.norm(centre - [0.0, 0.5 - radius, x])))  # optical frame, camera 0.5 m up
    assert dropped and min(dropped) == pytest.approx(0.76) and len(found) >= 8
    assert max(found) < 0.004


def test_the_arc_an_outline_spans_around_its_cone():
    axis = np.array([0.0, 0.0, 1.0])
    t = np.linspace(0.0, math.pi / 3, 20)  # a sixth of the outline
    rays = math.cos(0.1) * axis + math.sin(0.1) * np.column_stack([np.cos(t), np.sin(t), np.zeros_like(t)])
    assert trunk_point.arc_span(rays, axis) == pytest.approx(math.pi / 3)
    full = np.linspace(0.0, 2 * math.pi, 72, endpoint=False)
    ring = math.cos(0.1) * axis + math.sin(0.1) * np.column_stack([np.cos(full), np.sin(full), np.zeros_like(full)])
    assert trunk_point.arc_span(ring, axis) == pytest.approx(2 * math.pi * 71 / 72)


@pytest.mark.slow
def test_near_views_decide_the_tracks_and_so_the_approach_direction_in_the_lab():
    # lab_red_balls, Aliengo: the local line through the balls in view is tens of mrad off
    # the row (3 cm jitter), so the arm stands centimetres off although every relocation is
    # within a centimetre. Tracks weighted by range (a ball's view from 1 m decides it) give
    # the row's tangent instead. Seed 5 (BT.CPP's retry timing, the camera at 15 fps): the
    # local line 0.1, 5.0, 4.4, 0.4, 2.4 cm; the shipped tree 0.1, 0.7, 0.9, 0.8, 2.6 cm.
    # (Seed 4 had shown it at 5 fps with py_trees' retry: 2.6 cm against 0.6.)
    from vinum_bt.bench.mission import simulate_mission

    shipped = simulate_mission("lab_red_balls", "lab_red_balls", "aliengo", {}, 5)
    local_line = simulate_mission("lab_red_balls", "lab_red_balls", "aliengo", {"range_weighting": False, "tangent_window": 0.0}, 5)
    for score in (shipped, local_line):
        assert score.visited == score.total == 5 and score.false_vines == 0 and score.exit_code == 0
    assert float(np.mean(shipped.errors_m)) < 0.012 < 0.02 < float(np.mean(local_line.errors_m))


@pytest.mark.slow
def test_no_check_is_measured_from_a_sliver_of_a_ball(monkeypatch):
    # lab_red_balls, Aliengo, the camera at its 15 fps: after a corrective step a
    # landmark ball can show as a sliver in the image's corner, and the cone fitted to its
    # short outline arc moves centimetres (seed 7 before landmarks were held within 2 m:
    # a check measured the arm 4.7 cm off where it stood 0.1 cm off, and the fourth ball
    # ended 8.2 cm off). Seed 2: with slivers the third ball ends 3.8 cm off, 0.9 without.
    from vinum_bt.bench.accuracy import DEFAULT_CASES, run_mission

    lab = DEFAULT_CASES[-1]
    shipped = run_mission(lab, "ours", 2)
    monkeypatch.setattr(trunk_point, "SPHERE_MIN_ARC", 0.0)
    slivers = run_mission(lab, "ours", 2)
    for score in (shipped, slivers):
        assert score.visited == score.total == 5 and score.false_vines == 0 and score.status == "success"
    assert max(shipped.errors_m) < 0.02 < 0.03 < max(slivers.errors_m)


@pytest.mark.slow
def test_the_lab_measures_with_landmarks_within_two_metres():
    # lab_red_balls, Aliengo, seed 7: the first ball's sighting took its two landmarks from
    # the start, 2.1 and 2.9 m off; at 2.9 m the depth noise (0.4 cm x z^2) is 3.4 cm, the
    # landmarks then disagreed by 3 cm RMS, and the first ball ended 4.3 cm off. The lab
    # tree holds landmarks within 2 m (`sight_range`).
    from vinum_bt.bench.accuracy import DEFAULT_CASES
    from vinum_bt.bench.mission import simulate_mission

    lab = DEFAULT_CASES[-1]
    near = simulate_mission(lab.tree, lab.scenario, lab.profile, lab.params("ours"), 7)
    far = simulate_mission(lab.tree, lab.scenario, lab.profile, {**lab.params("ours"), "sight_range": 3.0}, 7)
    for score in (near, far):
        assert score.visited == score.total == 5 and score.false_vines == 0 and score.exit_code == 0
    assert near.errors_m[0] < 0.02 < 0.035 < far.errors_m[0]
