"""Closed-loop arrival: sight the vine before walking, check the arm-base residual after.

The paper's approach is open loop: the base walks to a goal computed from the
clustered detections and the arm starts wherever the odometry says the goal is.
These two leaves close the loop with the camera (the geometry, and why the target
is sighted *before* the walk, is in :mod:`vinum_bt.geometry.arrival`). Neither moves
the robot: each writes a goal, and the tree walks there with its own ``NavigateTo``
(``trees/subtrees/closed_loop.yaml``: the staging walk, the approach and the
corrective steps under the tree's ``selector``/``retry`` decorators).

* ``SightVine`` (between ``ComputeApproachPose`` and the walk) looks at a few
  frames from where the robot stands, finds the target trunk near its track, keeps
  the other trunks and stakes seen with it as landmarks, and writes the approach
  goal recomputed from this close, fresh sighting -- the heading from the row's
  confirmed vines around the target (``tangent_window``: the whole row seen so far)
  (:func:`~vinum_bt.geometry.arrival.row_tangent`) -- aimed through the controller's
  stopping band so the base stops at the goal rather than a band short of it. When
  the sighting has no landmark beyond the target (a row's end) and the target is far,
  it also writes ``stage_first`` true and a ``staging`` goal from which the camera
  still sees the target at close range (``stage``;
  :func:`~vinum_bt.geometry.arrival.view_standoff`): the tree walks there and sights
  again, so only a short last leg is walked open loop. When the target is not seen
  because it stands outside the camera's view (close spacing: right after an arrival
  the next trunk is beside the camera), the staging goal is a turn on the spot that
  brings it into view (:func:`~vinum_bt.geometry.viewing.view_turn`). A point nearer
  another vine's track than this vine's is never taken for the target.
* ``CheckArrival`` (after the walk) looks again, carries the sighted target into the
  current frame through the landmarks and computes the arm-base residual against its
  ideal point (``d`` beside the trunk): SUCCESS when it is within ``tolerance`` (or
  cannot be measured, or ``accept``), FAILURE with a corrective ``step`` goal
  otherwise. The steps taken for one sighting are counted in its
  :class:`Corrections` record (written by ``SightVine``). When no landmark is seen
  again (the last vine of a row: nothing beyond it), it *looks* (``look``): its step
  is a turn on the spot that brings the target itself into view; the checks after it
  measure the target there (the target is its own landmark) and step, still turned,
  until the residual is within ``look_tolerance``; then a step turns the base back
  (:func:`~vinum_bt.geometry.arrival.turn_goal`), and the checks after that correct
  from the target last measured. A look takes two of the arrival's ``tries`` and
  starts only when both fit, so the base is never left turned. Where ``SightVine``
  already sees that no landmark will be anywhere in view after the walk
  (``look_on_walk``), the walk itself ends turned: the look starts measured, with
  no turn of its own, and its turn back takes one try. An
  arrival nothing measured (no landmark, no look, or a vine not sighted before its
  walk) moves the map by the drift it most likely had, so the next vine's track is
  not left stale: the drift this arrival measured before its last step, else the
  drift the learned stride predicts for the walk (``CheckArrival._unmeasured``).

Both look through a :class:`FrameBatch`; with ``relax_blind`` one whose frames show no
object at all looks again with the segmenter's thresholds relaxed (in a fog patch the
bark fades out of the window learned in clear air).

Both take ``enabled``: false makes them succeed at once and touch nothing, so the
paper's open loop is one param away (``closed_loop`` in the trees). Events:
``sighted``, ``staged``, ``looked``, ``corrected`` (each corrective step asked for) and
``residual`` (the accepted one, which the report reads); viewers see ``residual``
through ``context.show``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.detect import DETECTOR_PORTS, TrunkSensing, sensing_from_ports
from vinum_bt.events import Corrected, Looked, Residual, Sighted, Staged
from vinum_bt.geometry.approach import approach_pose, arm_base_of
from vinum_bt.geometry.arrival import (
    Relocation,
    Sighting,
    arm_residual,
    landmarks_beyond,
    relocate,
    row_tangent,
    step_goal,
    take_sighting,
    turn_goal,
    view_standoff,
    with_farther_landmarks,
)
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.stride import StrideScale
from vinum_bt.geometry.viewing import CameraView, PointMerger, approach_geometry, half_fov, staging_pose, view_turn
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import Approach, Pose2D, RowLine, VineTrack, wrap_angle
from vinum_bt.validate import Range

__all__ = ["FrameBatch", "frame_batch", "Corrections", "SightVine", "CheckArrival"]


RELAXED_FRAMES = 4
"""Frames of a relaxed second look (FrameBatch's fallback), at least."""
RELAXED_SPREAD = 0.04
"""Metres (RMS): what a relaxed second look keeps holds this still over its frames (the gap re-look's ``relook_spread``)."""


class FrameBatch:
    """Detections of a few new frames from one standpoint, merged per object (non-blocking).

    Polls the camera; the merging (one point per object, no flicker, nothing beyond
    ``max_range``) is :class:`~vinum_bt.geometry.viewing.PointMerger`'s. With a
    ``fallback`` (made only when it is needed: a Mask R-CNN's is a second model),
    frames that showed no object at all within ``max_range`` are looked at again with
    it (``relaxed`` then says so): inside a fog patch the bark's colour
    fades out of the window a segmenter learned in clear air, though the trunk a
    metre away is still plain to see. Relaxed thresholds also pick fog and shadow out
    of the image, so that second look takes at least :data:`RELAXED_FRAMES` frames
    and keeps only the objects steady in all of them (:data:`RELAXED_SPREAD`), as the
    gap re-look does.
    """

    def __init__(self, sensing: TrunkSensing, frames: int, max_range: float, fallback: Callable[[], TrunkSensing] | None = None) -> None:
        if frames < 1:
            raise ValueError(f"frames must be at least 1, got {frames}")
        self.sensing = sensing
        self.frames = frames
        self.max_range = max_range
        self.fallback = fallback
        self.relaxed = False
        self._merger = PointMerger()

    def poll(self, here: Pose2D) -> list[tuple[float, float]] | None:
        """The merged points once ``frames`` new frames are in, else None."""
        detections = self.sensing.poll()
        if detections is not None:
            self._merger.add(detections)
        if self._merger.frames < self.frames:
            return None
        points = self._merger.points(here, self.max_range, RELAXED_SPREAD if self.relaxed else None)
        if not points and self.fallback is not None and not self.relaxed:
            self.sensing, self.relaxed, self._merger = self.fallback(), True, PointMerger()
            self.frames = max(self.frames, RELAXED_FRAMES)
            return None
        return points


def frame_batch(leaf: MissionLeaf, max_range: float, relax: bool = True) -> FrameBatch:
    """The :class:`FrameBatch` of a leaf's ``frames`` port, falling back to relaxed thresholds when ``relax`` and its ``relax_blind`` port say so.

    ``relax`` false where nothing is expected in view (the row's end beyond its last
    vine in clear air): a relaxed look there would only cost its frames.
    """
    fallback = (lambda: sensing_from_ports(leaf, relaxed=True)) if relax and leaf.get_input("relax_blind") else None
    return FrameBatch(sensing_from_ports(leaf), int(leaf.get_input("frames")), max_range, fallback)


def expects_objects(leaf: MissionLeaf, pose: Pose2D, where: Iterable[tuple[float, float]], max_range: float, margin: float | None = None) -> bool:
    """Whether any point of ``where`` (map frame) should show in the frames taken at ``pose``: ``margin`` (default ``blind_margin``) inside the view and within ``max_range``.

    The test for a relaxed second look (:func:`frame_batch`'s ``relax``): frames that
    show nothing where nothing could show (the row's end, a trunk the view's edge cuts
    off and the detector drops) are no sign that the bark has faded.
    """
    camera = _camera(leaf, float(leaf.get_input("blind_margin")) if margin is None else margin, 0.0)
    return any(camera.sees(pose, p) and math.hypot(p[0] - pose.x, p[1] - pose.y) <= max_range for p in where)


@dataclass
class Corrections:
    """The corrective steps asked for since a vine was sighted, and the first residual measured (metres).

    ``SightVine`` writes a fresh one with each sighting; the ``CheckArrival`` leaves of
    that arrival share it by reference, so the accepted ``residual`` event says how
    many steps it took and where it started. The drift each measurement found is kept,
    so a later one of the same arrival that disagrees with it by more than a corrective
    step can drift is known for landmarks paired with the wrong trunks.
    """

    vine_id: int
    walk_from: tuple[float, float] | None = None  # where the base stood when the vine was sighted, or not (odometry x, y): the walk starts there
    steps: int = 0
    first_m: float = math.nan
    measured: Relocation | None = None  # the motion the last measurement of this arrival found (rotation too)
    measured_at: tuple[float, float] = (0.0, 0.0)  # ... and where the robot stood (odometry x, y)
    looked: bool = False  # a look at the target was taken (one per arrival at most)
    look_yaw: float | None = None  # while turned to look: the heading to turn back to
    # the walk itself ended turned to look (SightVine: nothing else would be in view there), and was to stop here
    # (odometry x, y): it may creep on past while the turn finishes
    walk_to: tuple[float, float] | None = None
    look_first: Relocation | None = None  # the look's first measurement used ...
    look_first_at: tuple[float, float] = (0.0, 0.0)  # ... and where the robot stood (odometry x, y)
    why: str | None = None  # why the arrival ends unmeasured, when the look itself was not to be trusted
    look_measured: bool = False  # the look's first measurement is in (its ``looked`` event emitted)
    seen: Relocation | None = None  # the target as the look measured it, in the frame the robot believes now


_COMMON_PORTS = {
    **DETECTOR_PORTS,
    "enabled": PortInformation(bool, description="false: succeed at once and change nothing (the paper's open loop)", default_value=True),
    "frames": PortInformation(int, description="new frames looked at per measurement", default_value=2),
    "max_range": PortInformation(float, description="objects farther than this from the base (metres) are not used: far depth is noisy", default_value=3.0),
    "stop_band": PortInformation(
        float, description="the locomotion controller's stopping band (metres) that goals are aimed through; < 0 uses the robot profile's goal_tolerance", default_value=-1.0
    ),
    "timeout": PortInformation(float, description="mission seconds to wait for the frames of one measurement", default_value=15.0),
    "relax_blind": PortInformation(
        bool,
        description="frames that show no object at all are looked at again with the segmenter's thresholds relaxed (fog fades bark out of a learned window)",
        default_value=True,
    ),
    "blind_margin": PortInformation(
        float,
        description="... but only where an object is expected this far (radians) inside the camera's view and within max_range: a trunk at the view's edge is cut off and dropped, not faded",
        default_value=0.15,
    ),
    "look_margin": PortInformation(float, description="a look turns until the target is this far (radians) inside the camera's horizontal field of view", default_value=0.35),
    "look_range": PortInformation(
        float, description="... and at least this far (metres) from the camera (turning on the spot swings the camera towards a target beside the base)", default_value=0.35
    ),
    "look_clearance": PortInformation(
        float, description="a look turns only when the body's corners, swept round the base, stay this far (metres) from the target", default_value=0.1
    ),
}


def _stop_band(leaf: MissionLeaf) -> float:
    band = float(leaf.get_input("stop_band"))
    return leaf.context.robot.profile.motion.goal_tolerance if band < 0 else band


def _camera(leaf: MissionLeaf, margin: float, least: float) -> CameraView:
    """The robot profile's camera, its view less ``margin`` (radians), nearer than ``least`` (metres) left out."""
    cam = leaf.context.robot.profile.camera
    return CameraView((cam.mount_xyz[0], cam.mount_xyz[1]), cam.mount_rpy[2], half_fov(cam.cx, cam.width, cam.fx, margin), max(cam.depth_min, least))


def look_turn(leaf: MissionLeaf, pose: Pose2D, target: tuple[float, float], reach: float = 0.0) -> float | None:
    """The turn on the spot at ``pose`` after which the camera sees ``target`` for a look (``look_margin``, ``look_range``).

    None when no turn is needed (within the controller's yaw band), when none does it,
    or when the body's corners, swept round the base, would pass within
    ``look_clearance`` of the target. ``reach``: the target must stay in view from
    that much further along the heading too (:func:`~vinum_bt.geometry.viewing.view_turn`).
    """
    length, width, _ = leaf.context.robot.profile.body.size
    if math.hypot(target[0] - pose.x, target[1] - pose.y) - 0.5 * math.hypot(length, width) < float(leaf.get_input("look_clearance")):
        return None
    turn = view_turn(pose, target, _camera(leaf, float(leaf.get_input("look_margin")), float(leaf.get_input("look_range"))), reach=reach)
    if turn is None or abs(turn) <= leaf.context.robot.profile.motion.yaw_tolerance:
        return None
    return turn


class SightVine(MissionLeaf):
    """Sight the target trunk and its landmarks from here; write the refined, aimed approach goal (and a staging goal)."""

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
            description="the row direction at the target is the tangent of a line or parabola through the confirmed vines this far (metres) either side of it; 0: through the objects in view only",
            default_value=3.0,
        ),
        "stage": PortInformation(
            bool, description="with no landmark beyond a far target, ask for a staging walk (stage_first, staging) to sight it again from closer", default_value=True
        ),
        "view_margin": PortInformation(float, description="the staging pose keeps the target this far (radians) inside the camera's horizontal field of view", default_value=0.2),
        "stage_range": PortInformation(
            float, description="the staging pose keeps the target at least this far (metres) from the camera: its foot in view, its depth good", default_value=0.8
        ),
        "stage_slack": PortInformation(float, description="stage only when the walk is longer than the staging standoff by this much (metres)", default_value=0.3),
        "turn_margin": PortInformation(
            float,
            description="a target not seen because its track is out of view: turn on the spot until the track is this far (radians) inside the camera's horizontal field of view",
            default_value=0.35,
        ),
        "turn_range": PortInformation(float, description="... and at least this far (metres) from the camera", default_value=0.6),
        "landmark_reach": PortInformation(
            float,
            description="when no landmark within max_range stays in view from the goal (nor from an overshoot of it), objects up to this much farther (metres) are landmarks too",
            default_value=0.75,
        ),
        "overshoot": PortInformation(float, description="... the overshoot (metres past the goal along its heading) a landmark must stay in view from", default_value=0.3),
        "stride": PortInformation(
            StrideScale, required=False, description="the odometry's stride scale learned so far (CheckArrival): the walks are commanded through it; absent: as the odometry counts"
        ),
        "look": PortInformation(bool, description="CheckArrival looks at the target itself when no landmark is in view after the walk (its `look`)", default_value=True),
        "look_on_walk": PortInformation(
            bool,
            description=(
                "no landmark will be in view after the walk (a row's last vine): the walk ends turned to see the target itself, so CheckArrival's look needs no turn of"
                " its own (its turn back takes one of the tries)"
            ),
            default_value=True,
        ),
        "tries": PortInformation(int, description="the arrival's corrective steps (CheckArrival's tries): a walk ends turned only when its turn back fits", default_value=3),
    }
    OUTPUT_PORTS = {
        "sighting": PortInformation(Sighting, description="the target and its landmarks in the current frame (reset when the target is not seen)"),
        "goal": PortInformation(Pose2D, description="the approach goal, from the sighting when there is one, aimed through the stopping band"),
        "stage_first": PortInformation(bool, description="true: walk to `staging` and sight the vine again before the approach (always written)"),
        "staging": PortInformation(Pose2D, description="the staging goal, aimed through the stopping band (written when stage_first is true)"),
        "corrections": PortInformation(Corrections, description="a fresh record of the corrective steps of this arrival (CheckArrival counts them)"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._batch: FrameBatch | None = None
        self._started = 0.0

    def initialise(self) -> None:
        self._batch = None
        self._started = self.context.now()

    def _command(self, move: tuple[float, float]) -> tuple[float, float]:
        """The move to command for a true ``move``: through the stride scale learned, when there is one."""
        stride = self.optional_input("stride")
        return stride.command(move) if isinstance(stride, StrideScale) else move

    def _stage(self, vine_id: int, staging: Pose2D, standoff: float, turn: float | None = None) -> None:
        self._set_output("staging", staging)
        self._set_output("stage_first", True)
        self.emit(Staged(vine_id=vine_id, goal=staging, standoff_m=standoff, turn_rad=turn))

    def _turn_on_walk(self, goal: Pose2D, sighting: Sighting, max_range: float) -> float | None:
        """The turn the walk to ``goal`` ends with so the camera sees the target there: when no landmark of ``sighting`` is anywhere in view from ``goal`` and a look fits.

        A landmark at the very edge of the view from the goal is often still seen after
        the walk, and measures the arrival without any turn; where it is not, the check
        looks on the spot (CheckArrival's ``look``).
        """
        if not (self.get_input("look") and self.get_input("look_on_walk")) or int(self.get_input("tries")) < 1:
            return None
        if expects_objects(self, goal, sighting.landmarks, max_range, margin=0.0):
            return None
        # aimed at the goal itself, not through the stopping band: the controller stops on entering the band or, when the
        # turn is still going on, closer in (a walk aimed through the band would creep on past the goal, the target out of
        # the view's near end); the target must be in view from anywhere in that band
        return look_turn(self, goal, sighting.target, reach=-_stop_band(self))

    def update(self) -> Status:
        self._set_output("stage_first", False)
        if not self.get_input("enabled"):
            self.feedback_message = "open loop"
            return Status.SUCCESS
        max_range = float(self.get_input("max_range"))
        robot = self.context.robot
        pose = robot.base_pose()
        vine: VineTrack = self.get_input("vine")
        if self._batch is None:  # a relaxed second look only when the target stands in view (else a turn brings it there)
            in_view = expects_objects(self, pose, [(vine.x, vine.y)], max_range)
            self._batch = frame_batch(self, max_range + float(self.get_input("landmark_reach")), relax=in_view)
        seen = self._batch.poll(pose)
        if seen is None and self.context.now() - self._started < float(self.get_input("timeout")):
            self.feedback_message = "looking at the vine"
            return Status.RUNNING
        points: list[tuple[float, float]] = []
        beyond: list[tuple[float, float]] = []
        for p in seen or []:
            (points if math.hypot(p[0] - pose.x, p[1] - pose.y) <= max_range else beyond).append(p)
        approach: Approach = self.get_input("approach")
        row: RowLine = self.get_input("row")
        band = float(self.get_input("band"))
        record = Corrections(vine.id, walk_from=(pose.x, pose.y))
        self._set_output("corrections", record)
        tracks = self.get_input("filter").confirmed() if self.blackboard_client.exists("filter") else []
        rivals = [(t.x, t.y) for t in tracks if t.id != vine.id]
        sighting = take_sighting(vine.id, points, (vine.x, vine.y), row, float(self.get_input("associate_radius")), band, rivals, seen_from=(pose.x, pose.y))
        if sighting is not None and tracks:
            tangent = row_tangent([(t.x, t.y) for t in tracks], sighting.target, row, band, float(self.get_input("tangent_window")))
            if tangent is not None:
                sighting = dataclasses.replace(sighting, direction=tangent)
        goal = approach.goal
        turn = (
            view_turn(pose, (vine.x, vine.y), _camera(self, float(self.get_input("turn_margin")), float(self.get_input("turn_range"))))
            if sighting is None and self.get_input("stage")
            else None
        )
        if sighting is None and turn is not None and abs(turn) > robot.profile.motion.yaw_tolerance:
            self.reset_port("sighting")
            self._stage(vine.id, Pose2D(pose.x, pose.y, pose.yaw + turn), 0.0, turn)
            self.feedback_message = f"vine {vine.id} out of view: turning {turn:+.2f} rad to sight it"
        elif sighting is None:
            self.reset_port("sighting")
            self.emit(Sighted(vine_id=vine.id, seen=False, objects=len(points), relaxed=self._batch.relaxed or None))
            self.feedback_message = f"vine {vine.id} not seen: walking to its track"
        else:
            d, side = approach_geometry(approach)
            line = RowLine(point=sighting.target, direction=sighting.direction)
            goal = approach_pose(vine.id, sighting.target, line, (pose.x, pose.y), d, robot.profile.arm_mount, side).goal
            far = self.get_input("stage") and not landmarks_beyond(sighting, band)  # the farther objects' depth is too noisy to save the staging walk
            sighting = with_farther_landmarks(sighting, beyond, goal, _camera(self, 0.0, 0.0), float(self.get_input("overshoot")), band)
            self._set_output("sighting", sighting)
            camera = _camera(self, float(self.get_input("view_margin")), float(self.get_input("stage_range")))
            back = view_standoff(goal, sighting.target, camera.xy, camera.yaw, camera.half_fov, camera.min_range) if far else None
            if back is not None and math.hypot(goal.x - pose.x, goal.y - pose.y) > back + float(self.get_input("stage_slack")):
                staging = staging_pose(goal, back)
                self._stage(vine.id, step_goal(pose, self._command((staging.x - pose.x, staging.y - pose.y)), _stop_band(self), yaw=staging.yaw), back)
                self.feedback_message = f"vine {vine.id}: no landmark beyond it, staging {back:.2f} m short of the goal"
            else:
                moved = math.hypot(sighting.target[0] - vine.x, sighting.target[1] - vine.y)
                if self.blackboard_client.exists("filter"):
                    self.get_input("filter").place(vine.id, *sighting.target)
                turn = self._turn_on_walk(goal, sighting, max_range)
                if turn is not None:
                    record.looked, record.look_yaw, record.walk_to = True, goal.yaw, (goal.x, goal.y)
                    goal = turn_goal(goal, goal.yaw + turn, robot.profile.motion.yaw_tolerance)
                self.emit(
                    Sighted(
                        vine_id=vine.id,
                        seen=True,
                        target=sighting.target,
                        landmarks=len(sighting.landmarks),
                        track_offset_m=moved,
                        relaxed=self._batch.relaxed or None,
                        look_turn_rad=turn,
                    )
                )
                self.feedback_message = f"vine {vine.id} sighted {moved * 100:.0f} cm from its track, {len(sighting.landmarks)} landmark(s)" + (
                    f"; the walk ends turned {turn:+.2f} rad to see it" if turn is not None else ""
                )
        band = 0.0 if record.walk_to is not None else _stop_band(self)
        aimed = step_goal(pose, self._command((goal.x - pose.x, goal.y - pose.y)), band, yaw=goal.yaw)
        self._set_output("goal", aimed)
        self.context.show("goal", aimed)
        return Status.SUCCESS


class CheckArrival(MissionLeaf):
    """Measure the arm-base residual through the landmarks: SUCCESS within ``tolerance``, else FAILURE with a corrective ``step``."""

    INPUT_PORTS = {
        **_COMMON_PORTS,
        "vine": PortInformation(VineTrack, description="the vine arrived at"),
        "approach": PortInformation(Approach, description="the approach (gives d and the arm side)"),
        "sighting": PortInformation(Sighting, required=False, description="the sighting taken before the walk (SightVine); absent: nothing to check against"),
        "corrections": PortInformation(Corrections, required=False, description="the arrival's record of corrective steps (SightVine); absent: counted from none"),
        "tolerance": PortInformation(float, description="residual (metres) below which the arrival is accepted", default_value=0.03),
        "accept": PortInformation(bool, description="true: accept whatever is measured (the check after the last corrective step)", default_value=False),
        "match_radius": PortInformation(float, description="a landmark seen now pairs with its sighting within this distance (metres)", default_value=0.3),
        "filter": PortInformation(
            ClusterFilter,
            required=False,
            description="the row's clustering filter: moved by the measured drift when the arrival is accepted, so its tracks stay where the trunks are seen",
        ),
        "drift": PortInformation(
            Relocation, required=False, description="the drift measured at the last measured arrival: the filter is moved by it when this arrival cannot be measured"
        ),
        "stride": PortInformation(StrideScale, required=False, description="the stride scale learned from the walks measured before (absent: none yet)"),
        "learn_stride": PortInformation(bool, description="learn the odometry's stride scale from each walk's measured drift (learned_stride)", default_value=True),
        "look": PortInformation(
            bool,
            description="no landmark seen after the walk: turn on the spot to see the target itself, measure it, turn back and correct from that (takes 2 of the tries)",
            default_value=True,
        ),
        "tries": PortInformation(int, description="the corrective steps this arrival may take (the tree's retry): a look starts only when its two turns fit", default_value=3),
        "look_tolerance": PortInformation(
            float,
            description="turned to look, corrective steps are taken until the residual is within this (metres; at most `tolerance`): the turn back, which nothing measures, slips",
            default_value=0.015,
        ),
        "look_gate": PortInformation(
            float,
            description=(
                "a look that finds the target farther than this (metres) from where its sighting and the learned stride put it"
                " saw something else than the trunk (fog, a stake): it is not used"
            ),
            default_value=0.2,
        ),
        "track_landmarks": PortInformation(
            bool,
            description="a vine not sighted before its walk is measured against the map: its track is the target, the other tracks seen again are the landmarks",
            default_value=True,
        ),
        "track_tolerance": PortInformation(
            float,
            description="... and such an arrival is accepted within this residual (metres; at least `tolerance`): a track is coarser than a sighting, and a precise odometry's walk better than a step on it",
            default_value=0.06,
        ),
        "drift_gate": PortInformation(
            float,
            description=(
                "a measurement whose drift differs from the arrival's measurement before by more than this (metres, plus 30 % of the corrective step between them)"
                " paired its landmarks with the wrong trunks (a stake beside the path): it is not used"
            ),
            default_value=0.1,
        ),
    }
    OUTPUT_PORTS = {
        "step": PortInformation(Pose2D, description="the corrective step's goal, aimed through the stopping band (written on FAILURE)"),
        "residual": PortInformation(float, description="the accepted arm-base residual (metres; NaN when it could not be measured)"),
        "last_drift": PortInformation(Relocation, description="the drift this arrival measured (written when it is accepted measured; wire to drift's key)"),
        "learned_stride": PortInformation(StrideScale, description="the stride scale with this walk learned (written at the walk's first measurement; wire to stride's key)"),
        "aligned_at": PortInformation(
            tuple, description="where the robot stood (odometry x, y) when the filter was last moved onto the trunks: a later walk's drift is counted from here (RealignTracks)"
        ),
    }
    PORT_RANGES = {
        "drift_gate": Range(0.0, 10.0, positive=True),
        "look_gate": Range(0.0, 10.0, positive=True),
        "look_tolerance": Range(0.0, 10.0),
        "track_tolerance": Range(0.0, 10.0),
        "tries": Range(0, 100, integer=True),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._batch: FrameBatch | None = None
        self._since = 0.0

    def initialise(self) -> None:
        self._batch = None
        self._since = self.context.now()

    def _corrections(self, vine: VineTrack) -> Corrections:
        record = self.optional_input("corrections")
        return record if isinstance(record, Corrections) and record.vine_id == vine.id else Corrections(vine.id)

    def _finish(self, vine: VineTrack, record: Corrections, residual: tuple[float, float] | None, **data: Any) -> Status:
        size = math.hypot(*residual) if residual is not None else math.nan
        self._set_output("residual", size)
        event = {"vine_id": vine.id, "residual_m": size, "initial_m": record.first_m, "tries": record.steps, "measured": residual is not None, **data}
        stride = self.optional_input("stride")
        if isinstance(stride, StrideScale):
            event["stride_scale"] = stride.scale
        if self._batch is not None and self._batch.relaxed:
            event["relaxed"] = True
        self.context.show("residual", event)
        self.emit(Residual(**event))
        self.feedback_message = f"vine {vine.id}: residual {size * 100:.1f} cm after {record.steps} step(s)" if residual else f"vine {vine.id}: residual not measured"
        return Status.SUCCESS

    def _disagree(self, found: Relocation, pose: Pose2D, before: Relocation, before_at: tuple[float, float]) -> bool:
        """Whether the drifts ``found`` (at ``pose``) and ``before`` (measured at ``before_at``) differ by more than ``drift_gate`` plus 30 % of the step between them."""
        drift, earlier = found.shift_at(pose), before.shift_at(Pose2D(before_at[0], before_at[1], 0.0))
        step = math.hypot(pose.x - before_at[0], pose.y - before_at[1])
        return math.hypot(drift[0] - earlier[0], drift[1] - earlier[1]) > float(self.get_input("drift_gate")) + 0.3 * step

    def _implausible(self, found: Relocation, record: Corrections, pose: Pose2D) -> bool:
        """``found`` disagrees with the drift this arrival measured before by more than the corrective step between them can drift; else it is kept for the next."""
        if record.measured is not None and self._disagree(found, pose, record.measured, record.measured_at):
            return True
        record.measured, record.measured_at = found, (pose.x, pose.y)
        return False

    def _unmeasured(self, vine: VineTrack, record: Corrections, sighting: Sighting | None, why: str = "no landmark seen again") -> Status:
        """No landmark seen again: the map follows the drift this walk is expected to have had, so the next track is not stale.

        When this arrival was measured before its last corrective step, the drift that
        measurement found, plus what the stride scale predicts for the steps since; else,
        with a stride scale learned, the drift it predicts for the walk from where the
        target was sighted, or looked for (the stride's bias is what every walk shares;
        the foot slip of the walk last measured is not, and carrying it moved the map by
        decimetres the robot never drifted); else the drift last measured (a walk
        drifts much as the one before). This arrival's own motion is applied whole,
        rotation too, as its acceptance would have (its shift alone left the tracks 1-2 m
        ahead off by the rotation times that distance); any other only as a shift: a
        rotation about the map's origin applied again would swing the far end of the row.

        A vine not sighted before its walk (``sighting`` None) and not measured against
        the tracks either moves the map by the stride's prediction only: left unmoved, every such walk of a row in fog added its
        stride error to the next track's (``fog_patches`` seed 5: 23, 32, 42, 56 cm).
        """
        pose = self.context.robot.base_pose()
        stride = self.optional_input("stride")
        drift = self.optional_input("drift")
        stride_known = isinstance(stride, StrideScale)
        if not self.blackboard_client.exists("filter"):
            return self._finish(vine, record, None, reason=why)
        moved = (0.0, 0.0)  # the motion applied whole, as a drift under the robot
        if record.measured is not None:  # the motion this arrival measured, then the steps since
            self.get_input("filter").transform(record.measured.rotation, record.measured.translation)
            moved = record.measured.shift_at(pose)
            since = stride.drift((pose.x - record.measured_at[0], pose.y - record.measured_at[1])) if stride_known else (0.0, 0.0)
            shift, source = since, "the drift this arrival measured"
        elif stride_known and record.walk_from is not None:
            shift, source = stride.drift((pose.x - record.walk_from[0], pose.y - record.walk_from[1])), "the drift the stride scale predicts"
        elif isinstance(drift, Relocation) and sighting is not None:
            shift, source = drift.shift_at(pose), "the drift last measured"
        else:
            return self._finish(vine, record, None, reason=why)
        self.get_input("filter").transform(((1.0, 0.0), (0.0, 1.0)), shift)
        self._set_output("aligned_at", (pose.x, pose.y))
        return self._finish(vine, record, None, reason=f"{why}; the map moved by {source}", drift_m=math.hypot(moved[0] + shift[0], moved[1] + shift[1]))

    def _learn_stride(self, sighting: Sighting, pose: Pose2D, found: Relocation) -> None:
        """The walk from the sighting to here, against the drift the landmarks measured under the robot: one more walk for the stride scale."""
        if not self.get_input("learn_stride") or sighting.seen_from is None:
            return
        stride = self.optional_input("stride")
        walk = (pose.x - sighting.seen_from[0], pose.y - sighting.seen_from[1])
        self._set_output("learned_stride", (stride if isinstance(stride, StrideScale) else StrideScale()).learned(walk, found.shift_at(pose)))

    def _residual(self, pose: Pose2D, found: Relocation) -> tuple[float, float]:
        """The arm base of a base at ``pose`` minus its ideal point beside the target ``found`` carried into this frame."""
        d, _ = approach_geometry(self.get_input("approach"))
        return arm_residual(arm_base_of(pose, self.context.robot.profile.arm_mount), found.target, found.direction, d)

    def _expected_target(self, sighting: Sighting, pose: Pose2D) -> tuple[float, float]:
        """Where the target should be in the frame believed now: its sighting, carried by the drift the learned stride predicts for the walk since."""
        stride = self.optional_input("stride")
        if not isinstance(stride, StrideScale) or sighting.seen_from is None:
            return sighting.target
        shift = stride.drift((pose.x - sighting.seen_from[0], pose.y - sighting.seen_from[1]))
        return (sighting.target[0] + shift[0], sighting.target[1] + shift[1])

    def _look(self, vine: VineTrack, record: Corrections, sighting: Sighting, pose: Pose2D, why: str = "no landmark") -> Status | None:
        """Start a look: FAILURE with a ``step`` that turns the base on the spot until the target is in view; None when no look is due.

        Taken when no landmark is seen after the walk, or when two measurements of this
        arrival disagree (``why``): in a row that repeats every quarter or half metre
        (posts between close vines) the landmarks of one of them paired with the wrong
        trunks, and the target itself, measured directly, tells which.
        """
        if not self.get_input("look") or record.looked or record.steps + 2 > int(self.get_input("tries")):
            return None
        turn = look_turn(self, pose, self._expected_target(sighting, pose))
        if turn is None:
            return None
        record.looked, record.look_yaw = True, pose.yaw
        record.steps += 1
        self._set_output("step", turn_goal(pose, pose.yaw + turn, self.context.robot.profile.motion.yaw_tolerance))
        self.feedback_message = f"vine {vine.id}: {why}, turning {turn:+.2f} rad to look at the vine itself"
        return Status.FAILURE

    def _turned(self, vine: VineTrack, record: Corrections, sighting: Sighting, points: list[tuple[float, float]], pose: Pose2D) -> Status:
        """Turned to look: measure the target (its own landmark); FAILURE with a corrective ``step`` taken still turned, or with the ``step`` that turns the base back.

        While the target is in view, every corrective step is measured: the step keeps
        the heading, and the residual is the arm base's once the base has turned back
        on the spot (``look_yaw``). The base turns back when the residual is within
        ``look_tolerance`` (half the usual: the turn back slips, and nothing measures
        it), or when one more step would leave no try for the turn back; the
        checks after it correct from the last measurement here (``seen``), carried
        through the odometry. A measurement that finds the target farther than
        ``look_gate`` from where it should be -- its sighting, carried by the drift the
        learned stride predicts for the walk since (:meth:`_expected_target`) -- saw
        something else than the trunk -- depth lost to fog at close range, a stake -- and
        is not used: without one, the arrival is unmeasured, as without the look. Where
        the base stopped does not enter the gate: a walk that stopped short of its goal
        or crept past it only moves the arm, which the steps correct.
        """
        assert record.look_yaw is not None
        own = dataclasses.replace(sighting, landmarks=(sighting.target, *sighting.landmarks))
        found = relocate(own, points, float(self.get_input("match_radius")))
        residual = self._residual(Pose2D(pose.x, pose.y, record.look_yaw), found) if found is not None else None
        expected = self._expected_target(sighting, pose)
        used = found is not None and math.hypot(found.target[0] - expected[0], found.target[1] - expected[1]) <= float(self.get_input("look_gate"))
        if not record.look_measured:
            looked: dict[str, Any] = {"seen": found is not None, "on_walk": record.walk_to is not None or None}
            if found is not None and residual is not None:
                looked.update(shift_m=math.hypot(found.target[0] - sighting.target[0], found.target[1] - sighting.target[1]), residual_m=math.hypot(*residual), used=used)
            self.emit(Looked(vine_id=vine.id, turn_rad=float(wrap_angle(pose.yaw - record.look_yaw)), **looked))
            record.look_measured = True
        if used and found is not None and residual is not None:
            if self._look_disagrees(found, record, pose):
                return self._turn_back_unmeasured(vine, record, pose)
            record.seen = found
            size = math.hypot(*residual)
            if math.isnan(record.first_m):
                record.first_m = size
            tolerance = min(float(self.get_input("look_tolerance")), float(self.get_input("tolerance")))
            if size > tolerance and not self.get_input("accept") and record.steps + 2 <= int(self.get_input("tries")):
                return self._step(vine, record, pose, residual, found, "still turned")
        self._set_output("step", turn_goal(pose, record.look_yaw, self.context.robot.profile.motion.yaw_tolerance))
        record.look_yaw = None
        record.steps += 1
        if residual is None:
            what = "not seen"
        else:
            what = f"{math.hypot(*residual) * 100:.1f} cm off" + ("" if used else " (not used: past the gate)")
        self.feedback_message = f"vine {vine.id}: {what}; turning back"
        return Status.FAILURE

    def _look_disagrees(self, found: Relocation, record: Corrections, pose: Pose2D) -> bool:
        """Whether ``found`` puts the target elsewhere than the look's first measurement did, by more than the steps between can drift (``drift_gate``).

        Fog at the look's close range takes most of a trunk's depth, and what is left
        moves from frame to frame: a step taken on it, measured again, is decimetres
        off (``fog`` seed 5: 13 cm, then 26 after the step towards it).
        """
        if record.look_first is None:
            record.look_first, record.look_first_at = found, (pose.x, pose.y)
            return False
        return self._disagree(found, pose, record.look_first, record.look_first_at)

    def _turn_back_unmeasured(self, vine: VineTrack, record: Corrections, pose: Pose2D) -> Status:
        """The look's measurements disagree: trust none of them; FAILURE with the ``step`` that turns the base back where the look began (the arrival ends unmeasured)."""
        assert record.look_yaw is not None
        start = record.look_first_at
        self._set_output("step", turn_goal(Pose2D(start[0], start[1], pose.yaw), record.look_yaw, self.context.robot.profile.motion.yaw_tolerance))
        record.seen, record.measured, record.look_yaw = None, None, None
        record.why = "the look's measurements of the target disagree"
        record.steps += 1
        self.feedback_message = f"vine {vine.id}: {record.why}; turning back where the look began"
        return Status.FAILURE

    def update(self) -> Status:
        if not self.get_input("enabled"):
            self.feedback_message = "open loop"
            return Status.SUCCESS
        vine: VineTrack = self.get_input("vine")
        record = self._corrections(vine)
        unsighted = not self.blackboard_client.exists("sighting")
        if unsighted and not (self.get_input("track_landmarks") and self.blackboard_client.exists("filter")):
            return self._unmeasured(vine, record, None, why="the vine was not sighted before the walk")
        robot = self.context.robot
        pose = robot.base_pose()
        # a vine not sighted before its walk is measured against the map: its track is the target, the other tracks the landmarks
        sighting: Sighting = self._track_sighting(vine) if unsighted else self.get_input("sighting")
        if record.seen is not None and record.look_yaw is None:
            return self._measured(vine, record, sighting, record.seen, pose, tracks=unsighted)  # after a look: what it measured, no frames needed
        if self._batch is None:
            # a second, relaxed look only where something should be in view: the look's target, the sighting's landmarks, the map's tracks
            max_range = float(self.get_input("max_range"))
            expected = record.look_yaw is not None or expects_objects(self, pose, (sighting.target, *sighting.landmarks), max_range)
            self._batch = frame_batch(self, max_range, relax=expected)
        points = self._batch.poll(pose)
        if points is None:
            if self.context.now() - self._since >= float(self.get_input("timeout")):
                return self._finish(vine, record, None, reason="no frames")
            self.feedback_message = "measuring the arrival"
            return Status.RUNNING
        if record.look_yaw is not None:  # turned to look (whichever measurement asked for it): measure the target, then turn back
            return self._turned(vine, record, sighting, points, pose)
        found = relocate(sighting, points, float(self.get_input("match_radius")))
        if found is None and unsighted:
            return self._unmeasured(vine, record, None, why="the vine was not sighted before the walk, and no track is seen again")
        if found is None:
            return self._look(vine, record, sighting, pose) or self._unmeasured(vine, record, sighting, why=record.why or "no landmark seen again")
        return self._measured(vine, record, sighting, found, pose, tracks=unsighted)

    def _track_sighting(self, vine: VineTrack) -> Sighting:
        """A vine not sighted before its walk: the map stands in for the sighting, its other tracks (vines and stakes alike, all fixed) for the landmarks."""
        tracks = self.get_input("filter").confirmed()
        own = next(((t.x, t.y) for t in tracks if t.id == vine.id), (vine.x, vine.y))
        yaw = self.get_input("approach").goal.yaw
        return Sighting(vine.id, own, tuple((t.x, t.y) for t in tracks if t.id != vine.id), (math.cos(yaw), math.sin(yaw)))

    def _measured(self, vine: VineTrack, record: Corrections, sighting: Sighting, found: Relocation, pose: Pose2D, tracks: bool = False) -> Status:
        """The target carried here through the landmarks (``found``): accept the residual, or FAILURE with a corrective ``step``."""
        if record.seen is None:
            if self._implausible(found, record, pose):  # one of the two paired the wrong trunks: the target itself tells which, else the first stands
                why = "the landmarks seen now disagree with those seen before the last step"
                return self._look(vine, record, sighting, pose, why=why) or self._unmeasured(vine, record, sighting, why=why)
            if math.isnan(record.first_m):
                self._learn_stride(sighting, pose, found)
        residual = self._residual(pose, found)
        size = math.hypot(*residual)
        if math.isnan(record.first_m):
            record.first_m = size
        tolerance = max(float(self.get_input("tolerance")), float(self.get_input("track_tolerance")) if tracks else 0.0)
        if size <= tolerance or self.get_input("accept"):
            if self.blackboard_client.exists("filter"):
                self.get_input("filter").transform(found.rotation, found.translation)
                self._set_output("aligned_at", (pose.x, pose.y))
            self._set_output("last_drift", found)
            how = {"looked": True} if record.seen is not None else {"from_tracks": True} if tracks else {}
            return self._finish(vine, record, residual, landmarks=found.matched, landmark_rms_m=found.rms_m, drift_m=math.hypot(*found.translation), **how)
        return self._step(vine, record, pose, residual, found)

    def _step(self, vine: VineTrack, record: Corrections, pose: Pose2D, residual: tuple[float, float], found: Relocation, how: str = "") -> Status:
        """FAILURE with the corrective ``step`` that moves the arm base by minus ``residual``, the heading kept."""
        size = math.hypot(*residual)
        goal = step_goal(pose, (-residual[0], -residual[1]), _stop_band(self))
        self._set_output("step", goal)
        record.steps += 1
        self.emit(Corrected(vine_id=vine.id, residual_m=size, step=record.steps, goal=goal, landmarks=found.matched))
        self.context.show("residual", {"vine_id": vine.id, "residual_m": size, "tries": record.steps, "measured": True})
        self.feedback_message = f"vine {vine.id}: residual {size * 100:.1f} cm: corrective step {record.steps}" + (f", {how}" if how else "")
        return Status.FAILURE
