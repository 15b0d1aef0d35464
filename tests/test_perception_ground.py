"""Pixels clear of the ground: heights from depth and the camera's pose, wherever the map's origin sits and however the ground slopes.

Frames are ray-cast by hand: a ground plane and one upright board in front of the
camera, seen from any height, pitch and heading, with the map's ``z = 0`` anywhere and
the ground sloping up to 1 in 5 any way.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vinum_bt.frames import RGBDFrame
from vinum_bt.perception.ground import clear_of_ground, fit_ground, pixel_points

W, H = 160, 120
K = np.array([[120.0, 0.0, 80.0], [0.0, 120.0, 60.0], [0.0, 0.0, 1.0]])
OPTICAL_IN_BASE = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical z forward, x right, y down
CAMERA_XY = (1.5, -0.7)


def _frame(
    height: float, pitch: float, yaw: float, ground_z: float, board: tuple[float, float] | None = (2.0, 0.8), slope: tuple[float, float] = (0.0, 0.0)
) -> tuple[RGBDFrame, np.ndarray]:
    """A frame of the ground ``z = ground_z + slope . (xy - CAMERA_XY)``, the camera ``height`` above it, pitched down ``pitch``; and the board's pixel heights over the ground (NaN off it).

    ``board``: (distance ahead, height) of an upright board 0.3 m wide straight ahead.
    """
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    R = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]) @ OPTICAL_IN_BASE
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, (*CAMERA_XY, ground_z + height)
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    d = rays @ R.T  # map-frame direction per unit of depth, from the camera
    sx, sy_ = slope
    with np.errstate(divide="ignore", invalid="ignore"):
        t_ground = -height / (d[..., 2] - sx * d[..., 0] - sy_ * d[..., 1])
        depth = np.where(t_ground > 0, t_ground, np.nan)
        over = np.full((H, W), np.nan)
        if board is not None:
            ahead, top = board
            forward = d[..., 0] * cy + d[..., 1] * sy
            lateral = -d[..., 0] * sy + d[..., 1] * cy
            t = np.where(forward > 0, ahead / forward, np.nan)
            rise = height + t * (d[..., 2] - sx * d[..., 0] - sy_ * d[..., 1])  # over the ground below the hit point
            hit = (np.abs(t * lateral) < 0.15) & (rise > 0) & (rise < top) & ~(depth < t)
            depth = np.where(hit, t, depth)
            over = np.where(hit, rise, np.nan)
    frame = RGBDFrame(stamp=0.0, rgb=np.zeros((H, W, 3), np.uint8), depth=depth.astype(np.float32), K=K, T_map_camera=T)
    return frame, over


@settings(max_examples=80, deadline=None)
@given(
    height=st.floats(0.3, 1.2),
    pitch=st.floats(0.1, 0.6),
    yaw=st.floats(-math.pi, math.pi),
    ground_z=st.floats(-2.0, 2.0),
    slope=st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)),
)
def test_the_ground_is_never_clear_of_itself_and_an_upright_board_is(height, pitch, yaw, ground_z, slope):
    frame, over = _frame(height, pitch, yaw, ground_z, board=(min(height / math.tan(pitch), 4.0), 0.8), slope=slope)  # its foot near where the optical axis meets the ground
    clear = clear_of_ground(frame, 0.06, 8.0)
    board = np.isfinite(over)
    ground = np.isfinite(frame.depth) & ~board & (frame.depth < 8.0)
    assert board[over > 0.07].any() and ground.any()
    assert not clear[ground].any()
    assert clear[board & (over > 0.07) & (frame.depth < 8.0)].all()  # a centimetre over the clearance: the board's pixels are float32 depth
    assert not clear[board & (over < 0.05)].any()


def test_the_ground_plane_is_fitted_under_what_stands_on_it():
    frame, over = _frame(0.8, 0.3, 0.4, 1.2, board=(2.0, 0.8), slope=(0.15, -0.1))
    points = pixel_points(frame)
    a, b, c = fit_ground(points[np.isfinite(points[..., 2])])
    assert abs(a - 0.15) < 1e-3 and abs(b + 0.1) < 1e-3
    assert abs(c - (1.2 - 0.15 * CAMERA_XY[0] + 0.1 * CAMERA_XY[1])) < 1e-3  # the plane's height at x = y = 0


def test_beyond_the_range_nothing_is_clear_and_a_frame_without_depth_has_nothing_clear():
    frame, over = _frame(0.8, 0.3, 0.4, 0.0, board=(2.0, 0.8))
    assert clear_of_ground(frame, 0.06, 8.0).any()
    assert not clear_of_ground(frame, 0.06, 1.5).any()  # the board stands 2 m ahead
    blind = RGBDFrame(stamp=0.0, rgb=frame.rgb, depth=np.full((H, W), np.nan, np.float32), K=K, T_map_camera=frame.T_map_camera)
    assert not clear_of_ground(blind, 0.06, 8.0).any()
