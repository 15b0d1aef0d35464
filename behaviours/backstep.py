"""The back-step re-look: one more try at a vine before it is skipped.

A vine's visit can fail for reasons that do not last: the trunk was hidden in the
frames taken on the way (fog, a leaf, a person), or something stood in the way of
the approach. Before the tree records the vine skipped, ``BackStepGoal`` gives a
goal ``distance`` metres back up the row from where the robot stands
(:func:`vinum_bt.geometry.next_vine.back_step_pose`); the tree walks there,
re-detects (``sense_row``) and visits the vine once more. Only if that fails too is
the vine skipped with its reason.

The re-look is bounded: ``BackStepGoal`` succeeds at most once per vine, and FAILS
(so the tree goes straight on to the skip) when ``distance`` is 0 (disabled), when
the vine's outcome is already final in the vine book (refused by the ledger on a
resumed row, skipped by the operator), or when it already stepped back for this vine.
"""

from __future__ import annotations

from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.events import Backstep
from vinum_bt.geometry.next_vine import back_step_pose
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import FINAL, Pose2D, RowLine, VineTrack

__all__ = ["BackStepGoal"]


class BackStepGoal(MissionLeaf):
    """A goal ``distance`` metres back up the row, once per vine; FAILURE when disabled or spent."""

    INPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine whose visit just failed"),
        "row": PortInformation(RowLine, description="the working row line"),
        "book": PortInformation(VineBook, description="the row's vine book: a vine already final is not tried again"),
        "distance": PortInformation(float, description="metres stepped back up the row before the re-look; 0 disables it", default_value=0.6),
    }
    OUTPUT_PORTS = {
        "goal": PortInformation(Pose2D, description="the back-step pose, facing down the row"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._stepped: set[int] = set()

    def update(self) -> Status:
        distance = float(self.get_input("distance"))
        vine: VineTrack = self.get_input("vine")
        record = self.get_input("book").get(vine.id)
        if distance <= 0:
            self.feedback_message = "back-step disabled"
            return Status.FAILURE
        if record is not None and record.status in FINAL:
            self.feedback_message = f"vine {vine.id} already {record.status.value}"
            return Status.FAILURE
        if vine.id in self._stepped:
            self.feedback_message = f"vine {vine.id}: already looked again"
            return Status.FAILURE
        self._stepped.add(vine.id)
        goal = back_step_pose(self.get_input("row"), self.context.robot.base_pose(), distance)
        self._set_output("goal", goal)
        self.context.show("goal", goal)
        self.emit(Backstep(vine_id=vine.id, distance=distance, goal=(goal.x, goal.y)))
        self.feedback_message = f"vine {vine.id}: stepping back {distance:.2f} m to look again"
        return Status.SUCCESS
