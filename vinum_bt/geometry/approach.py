"""The approach pose: where the base must stand so the arm base is beside the trunk.

The paper builds a frame centred on the trunk with the row's heading (yaw to
quaternion), and puts the destination at an offset ``d`` along the row's lateral
direction. We make each step explicit:

1. ``n`` - the unit normal of the row pointing to the **robot's side** of the line
   (the side the robot stands on now, so it never has to cross the row);
2. the arm base target ``a = trunk + d * n``: at distance ``d`` from the trunk,
   on the perpendicular through it;
3. the yaw - parallel to the row, and of the two parallel headings the one that
   puts the trunk on the profile's ``arm_side`` (left: the base's +y axis points at
   the trunk); with the robot on the right of the row (seen along the direction of
   travel) and a left arm, that is the direction of travel itself;
4. the base goal ``b = a - R(yaw) @ arm_mount``: shifted by the arm mount, so the arm
   base - the point where the paper measured HyQReal's error - and not the body
   centre ends up beside the trunk.

``d``, ``arm_mount`` and ``arm_side`` come from the robot profile
(``config/robots/*.yaml``, :class:`vinum_bt.robot.profile.RobotProfile`).
"""

from __future__ import annotations

import math

from vinum_bt.types import ARM_SIDES, Approach, Pose2D, RowLine, RowSide

__all__ = ["approach_pose", "arm_base_of"]


def arm_base_of(pose: Pose2D, arm_mount: tuple[float, float]) -> tuple[float, float]:
    """Where the arm base is in the map when the base is at ``pose``."""
    return pose.transform_point(arm_mount[0], arm_mount[1])


def approach_pose(
    vine_id: int,
    trunk: tuple[float, float],
    row: RowLine,
    robot_xy: tuple[float, float],
    offset_d: float,
    arm_mount: tuple[float, float] = (0.0, 0.0),
    arm_side: RowSide = RowSide.LEFT,
) -> Approach:
    """The :class:`Approach` to ``trunk`` on ``row`` for a robot now at ``robot_xy``."""
    if not offset_d > 0:
        raise ValueError(f"the approach offset d must be positive, got {offset_d!r}")
    if arm_side not in ARM_SIDES:
        raise ValueError(f"arm_side must be 'left' or 'right', got {arm_side!r}")
    ux, uy = row.direction
    nx, ny = -uy, ux  # left normal of the row direction
    if (robot_xy[0] - trunk[0]) * nx + (robot_xy[1] - trunk[1]) * ny < 0:
        nx, ny = -nx, -ny  # point to the robot's side
    ax, ay = trunk[0] + offset_d * nx, trunk[1] + offset_d * ny
    # heading h with its arm-side normal pointing from the arm base to the trunk (-n)
    hx, hy = (-ny, nx) if arm_side == "left" else (ny, -nx)
    yaw = math.atan2(hy, hx)
    c, s = math.cos(yaw), math.sin(yaw)
    bx = ax - (c * arm_mount[0] - s * arm_mount[1])
    by = ay - (s * arm_mount[0] + c * arm_mount[1])
    return Approach(vine_id=vine_id, goal=Pose2D(bx, by, yaw), trunk=(float(trunk[0]), float(trunk[1])), arm_base=(ax, ay))
