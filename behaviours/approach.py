"""The approach waypoint: where the base must stand to work on the chosen vine.

``ComputeApproachPose`` wraps :func:`vinum_bt.geometry.approach.approach_pose` with the
robot profile's approach geometry (``approach.offset_d``, ``arm_mount``, ``arm_side`` in
``config/robots/*.yaml``): the arm base ends up at distance *d* beside the trunk on the
robot's side of the row, the body parallel to the row. ``offset_d`` and ``arm_side``
ports override the profile for one tree (0 and "" keep the profile's).
"""

from __future__ import annotations

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.errors import VinumError
from vinum_bt.geometry.approach import approach_pose
from vinum_bt.types import ARM_SIDES, Approach, Pose2D, RowLine, VineTrack

__all__ = ["ComputeApproachPose"]


class ComputeApproachPose(MissionLeaf):
    """Compute the base goal that puts the arm base at distance d beside the vine, parallel to the row."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine to approach"),
        "row": PortInformation(RowLine, description="the working row line (gives the heading)"),
        "offset_d": PortInformation(float, description="distance d (metres) from trunk to arm base; 0 uses the robot profile's", default_value=0.0),
        "arm_side": PortInformation(str, description="left or right: the side the vine must be on; '' uses the robot profile's", default_value=""),
    }
    OUTPUT_PORTS = {
        "approach": PortInformation(Approach, description="the approach: base goal, trunk, arm-base target"),
        "goal": PortInformation(Pose2D, description="the base goal pose (for NavigateTo)"),
    }

    def update(self) -> Status:
        profile = self.context.robot.profile
        vine: VineTrack = self.get_input("vine")
        d = float(self.get_input("offset_d")) or profile.approach_offset
        side = self.get_input("arm_side") or profile.arm_side
        if d <= 0 or side not in ARM_SIDES:
            raise VinumError(
                f"{self.name}: bad approach geometry d={d!r}, arm_side={side!r}",
                hint="offset_d must be positive metres and arm_side 'left' or 'right'",
            )
        pose = self.context.robot.base_pose()
        approach = approach_pose(vine.id, (vine.x, vine.y), self.get_input("row"), (pose.x, pose.y), d, profile.arm_mount, side)
        self._set_output("approach", approach)
        self._set_output("goal", approach.goal)
        self.context.show("goal", approach)
        self.feedback_message = f"vine {vine.id}: goal ({approach.goal.x:.2f}, {approach.goal.y:.2f}, {approach.goal.yaw:.2f} rad)"
        return Status.SUCCESS
