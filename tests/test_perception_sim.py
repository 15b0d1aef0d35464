"""Perception on simulator frames: trunk points against the true trunks, every lab ball found."""

import math

import pytest

from vinum_bt.perception.pipeline import make_detector
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.labels import mask_of
from vinum_bt.types import Pose2D

# poses beside the default row (vines along map +x from the origin, 0.8 m apart)
POSES = [Pose2D(-0.5, -1.2, 0.0), Pose2D(0.5, -1.0, 0.0), Pose2D(1.0, -0.8, 0.2), Pose2D(2.2, -0.9, -0.1)]


@pytest.fixture(scope="module")
def row_frames():
    with make_sim_robot("default_row", "hyqreal", seed=0, noise=False) as robot:
        vines = [t for t in robot.layout.targets if t.kind == "vine"]
        yield [robot.camera.capture(p, p, 1.0) for p in POSES], vines


@pytest.mark.parametrize("method", ["center", "lower_band", "bottom_center"])
def test_trunk_points_within_2cm_of_truth_at_1_to_2m_noise_off(row_frames, method):
    frames, vines = row_frames
    detector = make_detector("bark", method)
    checked = 0
    for frame in frames:
        cam = frame.T_map_camera[:3, 3]
        for det in detector.detect(frame):
            vine = min(vines, key=lambda v: math.hypot(v.x - det.x, v.y - det.y))
            if 1.0 <= math.hypot(vine.x - cam[0], vine.y - cam[1]) <= 2.0:
                assert math.hypot(vine.x - det.x, vine.y - det.y) < 0.02, (method, vine.id)
                checked += 1
    assert checked >= 5


def test_every_detection_is_a_real_vine(row_frames):
    frames, vines = row_frames
    for frame in frames:
        for det in make_detector("bark").detect(frame):
            assert min(math.hypot(v.x - det.x, v.y - det.y) for v in vines) < 0.1


def test_red_balls_finds_every_visible_ball_in_the_lab():
    with make_sim_robot("lab_red_balls", "aliengo", seed=0, noise=True) as robot:
        balls = [t for t in robot.layout.targets if t.kind == "ball"]
        detector = make_detector("red_balls")
        seen = set()
        # looking across the row (the camera is mounted turned 0.3 rad left): balls lined
        # up along the view merge into one colour blob, so the views are side-on
        for x in (-0.8, 0.0, 0.8, 1.6, 2.4, 3.2):
            pose = Pose2D(x, -1.4, math.pi / 2 - 0.3)
            frame = robot.camera.capture(pose, pose, 1.0)
            width = frame.shape[1]
            visible = set()
            for ball in balls:
                mask = mask_of(frame.segmentation, "ball", ball.id)
                cols = mask.any(axis=0).nonzero()[0]
                if mask.sum() >= 60 and cols[0] > 3 and cols[-1] < width - 4:  # not cut by the image side
                    visible.add(ball.id)
            found = set()
            for det in detector.detect(frame):
                ball = min(balls, key=lambda b: math.hypot(b.x - det.x, b.y - det.y))
                assert math.hypot(ball.x - det.x, ball.y - det.y) < 0.05  # never a false ball
                found.add(ball.id)
            assert found == visible
            seen |= found
        assert seen == {b.id for b in balls}  # every ball of the lab found somewhere
