"""Choosing where to go next: the next vine ahead, or a look-ahead when none is left.

``SelectNextVine`` wraps :func:`vinum_bt.geometry.next_vine.select_next_vine`: the
nearest unhandled confirmed vine ahead of the arm base along the row, none of them
within ``same_vine_radius`` of a vine handled, nor in line with one and within
``same_vine_fraction`` of the row's spacing along it once the spacing is known (a row
post; ``SAME_VINE_PORTS``, shared with ``RowComplete``). When there is
none it clears its ``vine`` output and fails, which the tree reads as "look ahead":
``LookAhead`` gives a goal ``distance`` metres further down the row, where the robot
detects again before the row is declared complete. ``TurnAround`` gives the goal
that turns the robot round (a little further on), for the way back along the other side.
"""

from __future__ import annotations

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.geometry.approach import arm_base_of
from vinum_bt.geometry.next_vine import LATERAL_TOLERANCE, look_ahead_pose, post_reach, select_next_vine, turn_around_pose
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.types import Pose2D, RowLine, VineTrack
from vinum_bt.validate import Range

__all__ = ["SAME_VINE_PORTS", "SAME_VINE_RANGES", "in_line_reach", "SelectNextVine", "LookAhead", "TurnAround"]

SAME_VINE_PORTS = {
    "same_vine_radius": PortInformation(float, description="a vine this close (metres) to a handled one is the same trunk seen twice", default_value=0.4),
    "same_vine_fraction": PortInformation(
        float,
        description="a track in line with a handled vine and this close along the row (in spacings, once the spacing is known) is a row post between two vines: half a spacing from each (0: never)",
        default_value=0.65,
    ),
    "spacing": PortInformation(float, description="the row's vine spacing (m) when known; 0 estimates it from the vines handled", default_value=0.0),
}
"""The ports of a leaf that tells a handled vine seen twice (or a post beside it) from a vine of its own."""
SAME_VINE_RANGES = {"same_vine_radius": Range(0.0, 5.0), "same_vine_fraction": Range(0.0, 0.95), "spacing": Range(0.0, 20.0)}


def in_line_reach(leaf: MissionLeaf, book: VineBook, tracks: list[VineTrack], row: RowLine | None) -> float:
    """How far (m) along ``row`` from a handled vine a track in line with it is a post, by ``leaf``'s ``SAME_VINE_PORTS`` (0 while the spacing is unknown, or with no row)."""
    if row is None:
        return 0.0
    return post_reach(book.found(tracks), row, float(leaf.get_input("spacing")), float(leaf.get_input("same_vine_fraction")))


class SelectNextVine(MissionLeaf):
    """Pick the nearest unhandled vine ahead on the row; FAILURE (and no vine) when none is left."""

    INPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines"),
        "row": PortInformation(RowLine, description="the working row line"),
        "book": PortInformation(VineBook, description="the row's vine book: handled vines are never chosen"),
        "lateral_tolerance": PortInformation(
            float, description="vines further than this from the row line (metres) belong to another row, or are clutter beside it", default_value=LATERAL_TOLERANCE
        ),
        "behind_tolerance": PortInformation(float, description="a vine up to this far (metres) behind the arm base still counts as ahead", default_value=0.25),
        **SAME_VINE_PORTS,
    }
    OUTPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine to visit next"),
    }
    PORT_RANGES = SAME_VINE_RANGES

    def update(self) -> Status:
        robot = self.context.robot
        book: VineBook = self.get_input("book")
        tracks: list[VineTrack] = self.get_input("tracks")
        row: RowLine = self.get_input("row")
        vine = select_next_vine(
            tracks,
            row,
            arm_base_of(robot.base_pose(), robot.profile.arm_mount),
            book.handled_ids(),
            float(self.get_input("lateral_tolerance")),
            float(self.get_input("behind_tolerance")),
            float(self.get_input("same_vine_radius")),
            in_line_reach(self, book, tracks, row),
        )
        if vine is None:
            self.reset_port("vine")
            self.feedback_message = "no vine left ahead"
            return Status.FAILURE
        self._set_output("vine", vine)
        self.context.show("current_vine", vine)
        self.feedback_message = f"vine {vine.id} at ({vine.x:.2f}, {vine.y:.2f})"
        return Status.SUCCESS


class LookAhead(MissionLeaf):
    """A goal ``distance`` metres further down the row from where the robot stands."""

    INPUT_PORTS = {
        "row": PortInformation(RowLine, description="the working row line"),
        "distance": PortInformation(float, description="how far (metres) to walk down the row before concluding it is done", default_value=2.0),
    }
    OUTPUT_PORTS = {
        "goal": PortInformation(Pose2D, description="the look-ahead pose, heading down the row"),
    }

    def update(self) -> Status:
        goal = look_ahead_pose(self.get_input("row"), self.context.robot.base_pose(), float(self.get_input("distance")))
        self._set_output("goal", goal)
        self.context.show("goal", goal)
        self.feedback_message = f"look ahead to ({goal.x:.2f}, {goal.y:.2f})"
        return Status.SUCCESS


class TurnAround(MissionLeaf):
    """A goal a little ahead of the robot, facing the other way (for ``NavigateTo``)."""

    INPUT_PORTS = {
        "advance": PortInformation(float, description="metres walked ahead before turning (brings the other line's last vines into the camera's view)", default_value=0.0),
    }
    OUTPUT_PORTS = {
        "goal": PortInformation(Pose2D, description="the position advance metres ahead, heading reversed"),
    }

    def update(self) -> Status:
        goal = turn_around_pose(self.context.robot.base_pose(), float(self.get_input("advance")))
        self._set_output("goal", goal)
        self.context.show("goal", goal)
        self.feedback_message = f"turn to {goal.yaw:.2f} rad"
        return Status.SUCCESS
