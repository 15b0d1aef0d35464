"""Closed-loop arrival: sight the vine before walking, measure the arm-base residual after, correct.

The paper's approach is open loop: the base walks to a goal computed from the
clustered detections and the arm starts wherever the odometry says the goal is.
These two leaves close the loop with the camera (the geometry, and why the target
is sighted *before* the walk, is in :mod:`vinum_bt.geometry.arrival`):

* ``SightVine`` (between ``ComputeApproachPose`` and ``NavigateTo``) looks at a few
  frames from where the robot stands, finds the target trunk near its track, keeps
  the other trunks and stakes seen with it as landmarks, recomputes the approach
  goal from this close, fresh sighting -- the heading from the row's confirmed vines
  around the target (``filter``, ``tangent_window``:
  :func:`~vinum_bt.geometry.arrival.row_tangent`), not from the 2-3 jittered trunks
  in view -- and aims it through the controller's stopping
  band so the base stops at the goal rather than a band short of it; when the
  sighting has no landmark beyond the target (a row's end) and the target is far, it
  first walks to a staging pose from which the camera still sees the target at
  close range (``stage``; :func:`~vinum_bt.geometry.arrival.view_standoff`) and
  sights it again there, so only a short last leg is walked open loop;
* ``CorrectArrival`` (after ``NavigateTo``) looks again, carries the sighted target
  into the current frame through the landmarks, computes the arm-base residual
  against its ideal point (``d`` beside the trunk) and, while it exceeds
  ``tolerance``, sends a short corrective step (at most ``max_tries``).

Both take ``enabled``: false makes them succeed at once and touch nothing, so the
paper's open loop is one param away (``closed_loop`` in the trees). Events:
``sighted``, ``corrected`` (each corrective step) and ``residual`` (the final one,
which the report reads); viewers see ``residual`` through ``context.show``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf, cancel_unfinished
from behaviours.detect import DETECTOR_PORTS, TrunkSensing, sensing_from_ports
from vinum_bt.events import Corrected, Residual, Sighted, Staged
from vinum_bt.geometry.approach import approach_pose, arm_base_of
from vinum_bt.geometry.arrival import Sighting, arm_residual, landmarks_beyond, relocate, row_tangent, step_goal, take_sighting, view_standoff
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.viewing import PointMerger, approach_geometry, half_fov, staging_pose
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import Task, TaskStatus
from vinum_bt.types import Approach, Pose2D, RowLine, VineTrack

__all__ = ["FrameBatch", "SightVine", "CorrectArrival"]


class FrameBatch:
    """Detections of a few new frames from one standpoint, merged per object (non-blocking).

    Polls the camera; the merging (one point per object, no flicker, nothing beyond
    ``max_range``) is :class:`~vinum_bt.geometry.viewing.PointMerger`'s.
    """

    def __init__(self, sensing: TrunkSensing, frames: int, max_range: float) -> None:
        if frames < 1:
            raise ValueError(f"frames must be at least 1, got {frames}")
        self.sensing = sensing
        self.frames = frames
        self.max_range = max_range
        self._merger = PointMerger()

    def restart(self) -> None:
        """Forget the frames seen so far."""
        self._merger = PointMerger()

    def poll(self, here: Pose2D) -> list[tuple[float, float]] | None:
        """The merged points once ``frames`` new frames are in, else None."""
        detections = self.sensing.poll()
        if detections is not None:
            self._merger.add(detections)
        if self._merger.frames < self.frames:
            return None
        return self._merger.points(here, self.max_range)


_COMMON_PORTS = {
    **DETECTOR_PORTS,
    "enabled": PortInformation(bool, description="false: succeed at once and change nothing (the paper's open loop)", default_value=True),
    "frames": PortInformation(int, description="new frames looked at per measurement", default_value=2),
    "max_range": PortInformation(float, description="objects farther than this from the base (metres) are not used: far depth is noisy", default_value=3.0),
    "stop_band": PortInformation(
        float, description="the locomotion controller's stopping band (metres) that goals are aimed through; < 0 uses the robot profile's goal_tolerance", default_value=-1.0
    ),
    "timeout": PortInformation(float, description="mission seconds for one measurement or one corrective step", default_value=15.0),
}


def _stop_band(leaf: MissionLeaf) -> float:
    band = float(leaf.get_input("stop_band"))
    return leaf.context.robot.profile.motion.goal_tolerance if band < 0 else band


class SightVine(MissionLeaf):
    """Sight the target trunk and its landmarks from here; write the refined, aimed approach goal."""

    INPUT_PORTS = {
        **_COMMON_PORTS,
        "vine": PortInformation(VineTrack, description="the vine about to be approached"),
        "row": PortInformation(RowLine, description="the working row line"),
        "approach": PortInformation(Approach, description="the approach computed from the vine's track (ComputeApproachPose)"),
        "associate_radius": PortInformation(float, description="the target is the object seen nearest the track within this (metres): drift tolerance", default_value=0.35),
        "band": PortInformation(float, description="objects within this distance (metres) of the row line refine the local row direction", default_value=0.3),
        "filter": PortInformation(
            ClusterFilter, required=False, description="the row's clustering filter: its confirmed vines give the row direction at the target (tangent_window)"
        ),
        "tangent_window": PortInformation(
            float,
            description="the row direction at the target is fitted through the confirmed vines this far (metres) either side of it (1.7 against jitter); 0: through the objects in view only",
            default_value=0.0,
        ),
        "stage": PortInformation(
            bool, description="with no landmark beyond the target, walk first to a staging pose that still sees it and sight it again there", default_value=True
        ),
        "view_margin": PortInformation(float, description="the staging pose keeps the target this far (radians) inside the camera's horizontal field of view", default_value=0.2),
        "stage_range": PortInformation(
            float, description="the staging pose keeps the target at least this far (metres) from the camera: its foot in view, its depth good", default_value=0.8
        ),
        "stage_timeout": PortInformation(float, description="mission seconds for the walk to the staging pose", default_value=60.0),
        "stage_slack": PortInformation(float, description="stage only when the walk is longer than the staging standoff by this much (metres)", default_value=0.3),
    }
    OUTPUT_PORTS = {
        "sighting": PortInformation(Sighting, description="the target and its landmarks in the current frame (reset when the target is not seen)"),
        "goal": PortInformation(Pose2D, description="the approach goal, from the sighting when there is one, aimed through the stopping band"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._batch: FrameBatch | None = None
        self._started = 0.0
        self._task: Task | None = None
        self._staged = False

    def initialise(self) -> None:
        self._batch = None
        self._started = self.context.now()
        self._task = None
        self._staged = False

    def _standoff(self, goal: Pose2D, target: tuple[float, float]) -> float | None:
        """How far short of ``goal`` the camera still sees ``target`` (the profile's camera), or None."""
        cam = self.context.robot.profile.camera
        fov = half_fov(cam.cx, cam.width, cam.fx, float(self.get_input("view_margin")))
        return view_standoff(goal, target, (cam.mount_xyz[0], cam.mount_xyz[1]), cam.mount_rpy[2], fov, max(cam.depth_min, float(self.get_input("stage_range"))))

    def update(self) -> Status:
        if not self.get_input("enabled"):
            self.feedback_message = "open loop"
            return Status.SUCCESS
        if self._batch is None:
            self._batch = FrameBatch(sensing_from_ports(self), int(self.get_input("frames")), float(self.get_input("max_range")))
        robot = self.context.robot
        if self._task is not None:
            status = self._task.status()
            if not status.done and self.context.now() - self._started < float(self.get_input("stage_timeout")):
                self.feedback_message = "walking to the staging pose"
                return Status.RUNNING
            if not status.done:
                self._task.cancel()
            self._task = None
            self._batch.restart()
            self._started = self.context.now()
        pose = robot.base_pose()
        points = self._batch.poll(pose)
        if points is None and self.context.now() - self._started < float(self.get_input("timeout")):
            self.feedback_message = "looking at the vine"
            return Status.RUNNING
        vine: VineTrack = self.get_input("vine")
        approach: Approach = self.get_input("approach")
        row: RowLine = self.get_input("row")
        sighting = take_sighting(vine.id, points or [], (vine.x, vine.y), row, float(self.get_input("associate_radius")), float(self.get_input("band")))
        if sighting is not None and self.blackboard_client.exists("filter"):
            confirmed = [(t.x, t.y) for t in self.get_input("filter").confirmed()]
            tangent = row_tangent(confirmed, sighting.target, row, float(self.get_input("band")), float(self.get_input("tangent_window")))
            if tangent is not None:
                sighting = dataclasses.replace(sighting, direction=tangent)
        goal = approach.goal
        if sighting is None:
            self.reset_port("sighting")
            self.emit(Sighted(vine_id=vine.id, seen=False, objects=len(points or [])))
            self.feedback_message = f"vine {vine.id} not seen: walking to its track"
        else:
            d, side = approach_geometry(approach)
            line = RowLine(point=sighting.target, direction=sighting.direction)
            goal = approach_pose(vine.id, sighting.target, line, (pose.x, pose.y), d, robot.profile.arm_mount, side).goal
            self._set_output("sighting", sighting)
            if self.get_input("stage") and not self._staged and not landmarks_beyond(sighting, float(self.get_input("band"))):
                back = self._standoff(goal, sighting.target)
                if back is not None and math.hypot(goal.x - pose.x, goal.y - pose.y) > back + float(self.get_input("stage_slack")):
                    staging = staging_pose(goal, back)
                    self._task = robot.navigate(step_goal(pose, (staging.x - pose.x, staging.y - pose.y), _stop_band(self), yaw=staging.yaw))
                    self._staged = True
                    self._started = self.context.now()
                    self.emit(Staged(vine_id=vine.id, goal=staging, standoff_m=back))
                    self.feedback_message = f"vine {vine.id}: no landmark beyond it, staging {back:.2f} m short of the goal"
                    return Status.RUNNING
            moved = math.hypot(sighting.target[0] - vine.x, sighting.target[1] - vine.y)
            self.emit(Sighted(vine_id=vine.id, seen=True, target=sighting.target, landmarks=len(sighting.landmarks), track_offset_m=moved, staged=self._staged))
            self.feedback_message = f"vine {vine.id} sighted {moved * 100:.0f} cm from its track, {len(sighting.landmarks)} landmark(s)"
        aimed = step_goal(pose, (goal.x - pose.x, goal.y - pose.y), _stop_band(self), yaw=goal.yaw)
        self._set_output("goal", aimed)
        self.context.show("goal", aimed)
        return Status.SUCCESS

    def terminate(self, new_status: Status) -> None:
        cancel_unfinished(self._task)
        self._task = None


class CorrectArrival(MissionLeaf):
    """Measure the arm-base residual through the landmarks; step to correct it while above ``tolerance``."""

    INPUT_PORTS = {
        **_COMMON_PORTS,
        "vine": PortInformation(VineTrack, description="the vine arrived at"),
        "approach": PortInformation(Approach, description="the approach (gives d and the arm side)"),
        "sighting": PortInformation(Sighting, required=False, description="the sighting taken before the walk (SightVine); absent: nothing to correct against"),
        "tolerance": PortInformation(float, description="residual (metres) below which the arrival is accepted", default_value=0.03),
        "max_tries": PortInformation(int, description="corrective steps at most", default_value=3),
        "match_radius": PortInformation(float, description="a landmark seen now pairs with its sighting within this distance (metres)", default_value=0.3),
        "filter": PortInformation(
            ClusterFilter, required=False, description="the row's clustering filter: moved by the measured drift so its tracks stay where the trunks are seen (optional)"
        ),
    }
    OUTPUT_PORTS = {
        "residual": PortInformation(float, description="the final arm-base residual (metres; NaN when it could not be measured)"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._batch: FrameBatch | None = None
        self._task: Task | None = None
        self._since = 0.0
        self._tries = 0
        self._first = math.nan

    def initialise(self) -> None:
        self._batch = None
        self._task = None
        self._since = self.context.now()
        self._tries = 0
        self._first = math.nan

    def _finish(self, vine: VineTrack, residual: tuple[float, float] | None, **data: Any) -> Status:
        size = math.hypot(*residual) if residual is not None else math.nan
        self._set_output("residual", size)
        record = {"vine_id": vine.id, "residual_m": size, "initial_m": self._first, "tries": self._tries, "measured": residual is not None, **data}
        self.context.show("residual", record)
        self.emit(Residual(**record))
        self.feedback_message = f"vine {vine.id}: residual {size * 100:.1f} cm after {self._tries} step(s)" if residual else f"vine {vine.id}: residual not measured"
        return Status.SUCCESS

    def update(self) -> Status:
        if not self.get_input("enabled"):
            self.feedback_message = "open loop"
            return Status.SUCCESS
        vine: VineTrack = self.get_input("vine")
        if not self.blackboard_client.exists("sighting"):
            return self._finish(vine, None, reason="the vine was not sighted before the walk")
        robot = self.context.robot
        timeout = float(self.get_input("timeout"))
        if self._task is not None:
            status = self._task.status()
            if not status.done and self.context.now() - self._since < timeout:
                self.feedback_message = f"corrective step {self._tries}"
                return Status.RUNNING
            if status is not TaskStatus.SUCCEEDED:
                if not status.done:
                    self._task.cancel()
                self._task = None
                return self._finish(vine, None, reason=f"corrective step {status.value}")
            self._task = None
            self._since = self.context.now()
            assert self._batch is not None
            self._batch.restart()
        if self._batch is None:
            self._batch = FrameBatch(sensing_from_ports(self), int(self.get_input("frames")), float(self.get_input("max_range")))
        pose = robot.base_pose()
        points = self._batch.poll(pose)
        if points is None:
            if self.context.now() - self._since >= timeout:
                return self._finish(vine, None, reason="no frames")
            self.feedback_message = "measuring the arrival"
            return Status.RUNNING
        sighting: Sighting = self.get_input("sighting")
        found = relocate(sighting, points, float(self.get_input("match_radius")))
        if found is None:
            return self._finish(vine, None, reason="no landmark seen again")
        d, _ = approach_geometry(self.get_input("approach"))
        residual = arm_residual(arm_base_of(pose, robot.profile.arm_mount), found.target, found.direction, d)
        size = math.hypot(*residual)
        if self._tries == 0:
            self._first = size
        if size <= float(self.get_input("tolerance")) or self._tries >= int(self.get_input("max_tries")):
            if self.blackboard_client.exists("filter"):
                self.get_input("filter").transform(found.rotation, found.translation)
            drift = math.hypot(*found.translation)
            return self._finish(vine, residual, landmarks=found.matched, landmark_rms_m=found.rms_m, drift_m=drift)
        goal = step_goal(pose, (-residual[0], -residual[1]), _stop_band(self))
        self._task = robot.navigate(goal)
        self._tries += 1
        self._since = self.context.now()
        self.emit(Corrected(vine_id=vine.id, residual_m=size, step=self._tries, goal=goal, landmarks=found.matched))
        self.context.show("residual", {"vine_id": vine.id, "residual_m": size, "tries": self._tries, "measured": True})
        self.feedback_message = f"residual {size * 100:.1f} cm: corrective step {self._tries}"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        cancel_unfinished(self._task)
        self._task = None
