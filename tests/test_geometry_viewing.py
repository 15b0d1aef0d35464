"""The pure viewing geometry of the closed-loop leaves: merged frames, field of view, staging, approach."""

from __future__ import annotations

import math

import pytest

from vinum_bt.geometry.approach import approach_pose
from vinum_bt.geometry.viewing import PointMerger, approach_geometry, half_fov, staging_pose
from vinum_bt.types import Pose2D, RowLine, RowSide, TrunkDetection


def test_merged_frames_keep_steady_near_objects_only() -> None:
    merger = PointMerger()
    here = Pose2D(0.0, 0.0, 0.0)
    merger.add([TrunkDetection(0.0, 1.0, 0.0, 0.0), TrunkDetection(0.0, 5.0, 0.0, 0.0), TrunkDetection(0.0, 2.0, 1.0, 0.0)])
    merger.add([TrunkDetection(0.1, 1.02, 0.0, 0.0), TrunkDetection(0.1, 5.0, 0.0, 0.0)])
    merger.add([TrunkDetection(0.2, 0.98, 0.0, 0.0), TrunkDetection(0.2, 5.0, 0.0, 0.0)])
    points = merger.points(here, max_range=3.0)  # 5 m: too far; (2, 1): seen in 1 of 3 frames (flicker)
    assert merger.frames == 3 and len(points) == 1
    assert points[0] == pytest.approx((1.0, 0.0), abs=1e-9)


def test_half_fov_is_to_the_nearer_image_edge_less_the_margin() -> None:
    assert half_fov(320.0, 640.0, 320.0) == pytest.approx(math.pi / 4)
    assert half_fov(200.0, 640.0, 200.0, margin=0.1) == pytest.approx(math.pi / 4 - 0.1)  # cx off centre


def test_staging_pose_is_back_along_the_goal_heading() -> None:
    pose = staging_pose(Pose2D(2.0, 1.0, math.pi / 2), 0.5)
    assert (pose.x, pose.y, pose.yaw) == pytest.approx((2.0, 0.5, math.pi / 2))


@pytest.mark.parametrize("side", [RowSide.LEFT, RowSide.RIGHT])
def test_approach_geometry_recovers_the_offset_and_arm_side(side: RowSide) -> None:
    row = RowLine((0.0, 0.0), (1.0, 0.0))
    approach = approach_pose(3, (1.0, 0.0), row, (0.5, -1.0), 0.6, (0.2, 0.1), side)
    d, found = approach_geometry(approach)
    assert d == pytest.approx(0.6) and found is side
