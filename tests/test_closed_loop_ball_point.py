"""The lab balls' point: the ``sphere`` trunk point finds a ball's centre even where the image edge cuts it.

This was the cause of our method losing to the paper's on the lab balls: right after a
prune, the next ball sits in the bottom corner of the Aliengo's camera, cut off, and
the centroid of the part seen is centimetres from the ball's centre.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.perception.pipeline import make_detector
from vinum_bt.perception.trunk_point import fit_cone
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.types import Pose2D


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


@pytest.mark.slow
def test_near_views_decide_the_tracks_and_so_the_approach_direction_in_the_lab():
    # lab_red_balls, Aliengo, seed 4: the local line through the balls in view was 20-35 mrad
    # off the row (3 cm jitter), so the arm stood 2-5 cm off (mean 2.6) with every relocation
    # within 0.6 cm. Tracks weighted by range (a ball's view from 1 m decides it) give the row's
    # tangent instead: 1.3, 0.0, 0.8, 0.3, 0.4 cm.
    from vinum_bt.bench.mission import simulate_mission

    shipped = simulate_mission("lab_red_balls", "lab_red_balls", "aliengo", {}, 4)
    local_line = simulate_mission("lab_red_balls", "lab_red_balls", "aliengo", {"range_weighting": False, "tangent_window": 0.0}, 4)
    for score in (shipped, local_line):
        assert score.visited == score.total == 5 and score.false_vines == 0 and score.exit_code == 0
    assert float(np.mean(shipped.errors_m)) < 0.012 < 0.02 < float(np.mean(local_line.errors_m))
