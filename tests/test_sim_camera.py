"""The simulated RGB-D camera: depth equals the geometry, the pose convention, the faults."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.labels import mask_of
from vinum_bt.types import Pose2D

REPO = Path(__file__).resolve().parent.parent
FIX = Path(__file__).parent / "fixtures" / "sim"
WALL, FLAT = FIX / "wall.yaml", FIX / "flat.yaml"
RADIUS = 0.1  # wall.yaml's trunk: diameter 0.2 m at (2, 0)


def _cylinder_depth(u: np.ndarray, fx: float, cx: float, distance: float) -> np.ndarray:
    """Optical-axis depth of the ray through column ``u`` hitting a vertical cylinder ahead."""
    xn = (u - cx) / fx
    # (t xn)^2 + (t - distance)^2 = r^2, nearest root
    a, b, c = xn**2 + 1.0, -2.0 * distance, distance**2 - RADIUS**2
    disc = b * b - 4 * a * c
    return np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.nan)


@pytest.mark.parametrize("distance", [1.0, 2.5])
def test_depth_matches_the_geometry_with_noise_off(distance: float) -> None:
    # camera 0.4 m ahead of base_link: put it `distance` from the trunk axis
    with make_sim_robot(WALL, FLAT, noise=False, start=Pose2D(2.0 - distance - 0.4, 0.0, 0.0)) as robot:
        frame = robot.frame()
        K = frame.K
        row = int(K[1, 2])
        trunk = mask_of(frame.segmentation, "vine", 0)[row]
        cols = np.flatnonzero(trunk)
        assert cols.size > 10
        inner = cols[2:-2]  # leave the silhouette's edge pixels
        expected = _cylinder_depth(inner.astype(float), K[0, 0], K[0, 2], distance)
        measured = frame.depth[row, inner]
        assert np.nanmax(np.abs(measured - expected)) < 0.01
        centre = frame.depth[row, int(K[0, 2])]
        assert centre == pytest.approx(distance - RADIUS, abs=0.01)


def test_silhouette_width_matches_the_intrinsics() -> None:
    with make_sim_robot(WALL, FLAT, noise=False, start=Pose2D(0.6, 0.0, 0.0)) as robot:
        frame = robot.frame()
        row = int(frame.K[1, 2])
        width_px = mask_of(frame.segmentation, "vine", 0)[row].sum()
        half_angle = math.asin(RADIUS / 1.0)
        expected = 2 * frame.K[0, 0] * math.tan(half_angle)
        assert abs(width_px - expected) <= 3


def test_frame_pose_is_the_believed_pose_in_the_optical_convention() -> None:
    with make_sim_robot(WALL, FLAT, noise=False, start=Pose2D(0.0, 0.0, 0.3)) as robot:
        T = robot.frame().T_map_camera
        # optical z (forward) along the base heading, x (right) to the base's right, y down
        assert T[:3, 2] == pytest.approx([math.cos(0.3), math.sin(0.3), 0.0], abs=1e-9)
        assert T[:3, 0] == pytest.approx([math.sin(0.3), -math.cos(0.3), 0.0], abs=1e-9)
        assert T[:3, 1] == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)
        # mount 0.4 m ahead, 0.2 m above a 0.5 m base
        assert T[:3, 3] == pytest.approx([0.4 * math.cos(0.3), 0.4 * math.sin(0.3), 0.7], abs=1e-9)
        # the frame carries the estimate: move the truth only, the stamped pose stays
        robot.base.true = Pose2D(0.5, 0.5, 0.0)
        robot.advance(1.0)
        assert robot.frame().T_map_camera == pytest.approx(T)


def test_depth_noise_grows_with_distance_squared() -> None:
    stds = {}
    for distance in (1.0, 2.0):
        with make_sim_robot(WALL, FLAT, start=Pose2D(2.0 - distance - 0.4, 0.0, 0.0)) as robot:
            # make the camera noisy; flat.yaml has no noise
            robot.camera.spec = type(robot.camera.spec)(**{**robot.camera.spec.__dict__, "noise_at_1m": 0.01})
            residuals = []
            for _ in range(6):
                robot.advance(robot.render_period)
                f = robot.frame()
                row = int(f.K[1, 2])
                u = int(f.K[0, 2])
                residuals.append(f.depth[row - 2 : row + 3, u - 1 : u + 2].ravel() - (distance - RADIUS))
            stds[distance] = float(np.nanstd(np.concatenate(residuals)))
    ratio = stds[2.0] / stds[1.0]
    assert 2.0 < ratio < 8.0  # (1.9/0.9)^2 = 4.5


def test_range_limits_give_nan() -> None:
    with make_sim_robot(REPO / "config/scenarios/default_row.yaml", REPO / "config/robots/aliengo.yaml", noise=False) as robot:
        f = robot.frame()
        sky = mask_of(f.segmentation, "background")
        assert sky.any() and np.isnan(f.depth[sky]).all()
        valid = f.depth[np.isfinite(f.depth)]
        spec = robot.profile.camera
        assert valid.min() >= spec.depth_min and valid.max() <= spec.depth_max


def test_fog_fades_colour_and_drops_depth_more_far_away() -> None:
    clear = make_sim_robot(REPO / "config/scenarios/default_row.yaml", REPO / "config/robots/hyqreal.yaml", seed=3)
    foggy = make_sim_robot(REPO / "config/scenarios/fog.yaml", REPO / "config/robots/hyqreal.yaml", seed=3)
    with clear, foggy:
        fc, ff = clear.frame(), foggy.frame()
        ground = mask_of(fc.segmentation, "ground")
        truth = np.where(np.isfinite(fc.depth), fc.depth, 0)
        near = ground & (truth > 0.5) & (truth < 2.0)
        far = ground & (truth > 5.0) & (truth < 10.0)
        lost_near = np.isnan(ff.depth[near]).mean()
        lost_far = np.isnan(ff.depth[far]).mean()
        assert lost_far > lost_near + 0.2
        # the contrast between trunks and the ground behind them shrinks with distance
        band = (truth > 3.0) & (truth < 6.0)
        trunk, soil = mask_of(fc.segmentation, "vine") & band, ground & band
        assert trunk.sum() > 50
        gap_clear = np.abs(fc.rgb[trunk].mean(0) - fc.rgb[soil].mean(0)).sum()
        gap_fog = np.abs(ff.rgb[trunk].mean(0) - ff.rgb[soil].mean(0)).sum()
        assert gap_fog < 0.6 * gap_clear


def test_frames_render_only_when_a_camera_period_has_passed() -> None:
    with make_sim_robot(WALL, FLAT, noise=False) as robot:
        a = robot.frame()
        assert robot.frame() is a and robot.camera.renders == 1
        robot.advance(robot.render_period / 2)
        assert robot.frame() is a
        robot.advance(robot.render_period / 2)
        b = robot.frame()
        assert b is not a and b.stamp == pytest.approx(robot.render_period) and robot.camera.renders == 2
