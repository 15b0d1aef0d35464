"""The gap re-look: before a row is declared complete, look again where a vine should be.

A vine the camera never picked out on the walk down the row (a one-off darker or
thinner trunk, one hidden from the path) leaves a gap in the vines handled. Before
``RowComplete`` records such a gap as a suspected-missing vine, the tree
(``trees/subtrees/gap_relook.yaml``) walks back to look at it again:

* ``NextGap`` finds the next gap (longer than ``gap_factor`` spacings between the
  vines handled, or short of ``expected_vines`` at the row's end:
  :func:`vinum_bt.geometry.row_gaps.suspected_missing`) not looked at yet, and gives the
  pose from which the camera sees where the vine should stand
  (:func:`vinum_bt.geometry.row_gaps.gap_view_pose`); FAILURE when none is left, at
  most ``max_looks`` per row, or when ``enabled`` is false.
  With ``row_end`` it gives instead the one place a next vine would stand, a
  spacing past the last vine handled (:func:`vinum_bt.geometry.row_gaps.past_the_end`):
  the row's *end look*, which ``row_mission.yaml`` runs when no vine is left ahead,
  before the look-ahead walk (a last vine the row's learned bark leaves out is
  otherwise passed by unseen, and with no vine count known nothing says it was there).
* the tree walks there (``NavigateTo``); ``RealignTracks`` moves the row's tracks onto
  the vines seen from there (a rigid fit of the confirmed vines to the trunks seen:
  the walk back down the row drifts the robot's map frame by decimetres, and detections
  made in it would otherwise start duplicates of vines already handled), and the gap's
  expected position with them; then
  ``RelaxedLook`` detects with relaxed thresholds (the whole bark range, smaller blobs:
  :meth:`~vinum_bt.perception.pipeline.TrunkDetector.relaxed`) for a few frames, and
  only the detections that make one tight cluster at the expected position
  (:func:`vinum_bt.geometry.row_gaps.trunk_at`) enter the row's filter: what relaxed
  thresholds pick out of fog or shadow wanders by a decimetre from frame to frame, and
  as a track it would become a false vine, or a vine on the row never visited;
* ``SelectGapVine`` picks the unhandled confirmed vine within ``radius`` of the
  expected position (FAILURE when there is none), which the tree then visits like
  any other.

A vine still not found stays a gap, and ``RowComplete`` records it as suspected
missing: the row is incomplete.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from behaviours.correction import FrameBatch, frame_batch
from behaviours.detect import DETECTOR_PORTS, TrunkSensing, sensing_from_ports
from behaviours.filtering import feed_filter
from behaviours.next_vine import SAME_VINE_PORTS, SAME_VINE_RANGES, in_line_reach
from vinum_bt.events import GapRelook, Realigned
from vinum_bt.geometry.arrival import fit_matched
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.next_vine import same_trunk_ids, tracks_near
from vinum_bt.geometry.row_gaps import gap_view_pose, past_the_end, suspected_missing, trunk_at
from vinum_bt.geometry.stride import StrideScale
from vinum_bt.geometry.viewing import half_fov
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import Pose2D, RowLine, TrunkDetection, VineTrack
from vinum_bt.validate import Range

__all__ = ["NextGap", "RealignTracks", "RelaxedLook", "SelectGapVine"]


def look_radius(leaf: MissionLeaf) -> float:
    """The leaf's ``radius``, no wider than the row's clustering window (its ``filter``, narrowed to the spacing once that is known).

    In a 0.5 m row a post stands a quarter metre from the vines, inside the 0.3 m
    radius around the position a vine is expected at past the row's end; the window
    narrowed to 0.3 spacings (0.15 m) keeps it out, as it keeps it out of the vine's track.
    """
    radius = float(leaf.get_input("radius"))
    cluster = leaf.optional_input("filter")
    return min(radius, cluster.radius) if isinstance(cluster, ClusterFilter) else radius


class NextGap(MissionLeaf):
    """The next gap in the row not looked at yet, and the pose that sees it; FAILURE when none is left."""

    INPUT_PORTS = {
        "book": PortInformation(VineBook, description="the row's vine book: the vines handled"),
        "tracks": PortInformation(list[VineTrack], required=False, description="the confirmed vines: a handled vine is where its track is now (the map follows the drift)"),
        "row": PortInformation(RowLine, description="the working row line"),
        "spacing": PortInformation(float, description="the row's vine spacing (m) when known; 0 estimates it from the vines handled", default_value=0.0),
        "gap_factor": PortInformation(float, description="a gap longer than this many spacings between handled vines is looked at again", default_value=1.5),
        "expected_vines": PortInformation(int, description="vines the row holds when known (0: unknown): the missing ones at the row's end are looked for too", default_value=0),
        "enabled": PortInformation(bool, description="look at gaps again before the row is declared complete", default_value=True),
        "row_end": PortInformation(
            bool, description="look one spacing past the last vine handled instead of at the gaps (the end look, before the row's look-ahead walk)", default_value=False
        ),
        "max_looks": PortInformation(int, description="gaps looked at again per row at most", default_value=4),
        "offset_d": PortInformation(float, description="distance d (metres) from trunk to arm base; 0 uses the robot profile's", default_value=0.0),
        "view_margin": PortInformation(float, description="the expected position stays this far (radians) inside the camera's horizontal field of view", default_value=0.4),
        "view_range": PortInformation(float, description="and at least this far (metres) from the camera", default_value=0.8),
    }
    OUTPUT_PORTS = {
        "expected": PortInformation(tuple, description="where the row's spacing expects the vine (x, y), map frame"),
        "goal": PortInformation(Pose2D, description="the pose from which the camera sees it, facing along the row"),
    }
    PORT_RANGES = {
        "spacing": Range(0.0, 20.0),
        "gap_factor": Range(1.01, 10.0),
        "expected_vines": Range(0, 100_000, integer=True),
        "max_looks": Range(0, 1000, integer=True),
        "offset_d": Range(0.0, 10.0),
        "view_margin": Range(0.0, 1.5),
        "view_range": Range(0.0, 20.0),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._looked: list[tuple[float, float]] = []

    def update(self) -> Status:
        if not self.get_input("enabled"):
            self.feedback_message = "gap re-look disabled"
            return Status.FAILURE
        if len(self._looked) >= int(self.get_input("max_looks")):
            self.feedback_message = f"{len(self._looked)} gap(s) looked at: no more this row"
            return Status.FAILURE
        book: VineBook = self.get_input("book")
        row: RowLine = self.get_input("row")
        found = book.found(self.optional_input("tracks", ()))
        spacing = float(self.get_input("spacing"))
        row_end = bool(self.get_input("row_end"))
        if row_end:
            expected = past_the_end(found, row, spacing=spacing)
        else:
            expected = suspected_missing(found, row, spacing=spacing, factor=float(self.get_input("gap_factor")), expected_vines=int(self.get_input("expected_vines")))
        near = 0.4 * (spacing or 0.8)  # the same gap, seen again after a refit
        fresh = [p for p in expected if all(math.hypot(p[0] - q[0], p[1] - q[1]) > near for q in self._looked)]
        robot = self.context.robot
        pose = robot.base_pose()
        profile, cam = robot.profile, robot.profile.camera
        fov = half_fov(cam.cx, cam.width, cam.fx, float(self.get_input("view_margin")))
        d = float(self.get_input("offset_d")) or profile.approach_offset
        for point in sorted(fresh, key=lambda p: math.hypot(p[0] - pose.x, p[1] - pose.y)):
            self._looked.append(point)
            goal = gap_view_pose(
                point,
                row,
                (pose.x, pose.y),
                d,
                profile.arm_mount,
                profile.arm_side,
                (cam.mount_xyz[0], cam.mount_xyz[1]),
                cam.mount_rpy[2],
                fov,
                float(self.get_input("view_range")),
            )
            if goal is None:
                continue
            self._set_output("expected", point)
            self._set_output("goal", goal)
            self.context.show("goal", goal)
            self.emit(GapRelook(expected=point, goal=goal, row_end=row_end))
            where = "past the last vine" if row_end else "at the gap"
            self.feedback_message = f"looking again {where} at ({point[0]:.2f}, {point[1]:.2f}) from ({goal.x:.2f}, {goal.y:.2f})"
            return Status.SUCCESS
        self.feedback_message = "no gap left to look at"
        return Status.FAILURE


class RelaxedLook(MissionLeaf):
    """Look at a vine's expected position with relaxed thresholds; a tight cluster there enters the row's filter, nothing else does."""

    INPUT_PORTS = {
        **DETECTOR_PORTS,
        "expected": PortInformation(tuple, description="where the row's spacing expects the vine (NextGap)"),
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter: only the trunk found at the expected position is merged"),
        "frames": PortInformation(int, description="new frames looked at (one without detections still counts)", default_value=5),
        "radius": PortInformation(
            float, description="detections this close (metres) to the expected position are looked at (no farther than the filter's window)", default_value=0.3
        ),
        "max_spread": PortInformation(
            float,
            description="... and make a trunk when they stand this close (RMS metres) to their mean: fog and shadow picked out by relaxed thresholds wander",
            default_value=0.04,
        ),
        "timeout": PortInformation(float, description="mission seconds for the frames", default_value=10.0),
    }
    OUTPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="every confirmed vine of the row's filter, after the look"),
    }
    PORT_RANGES = {"frames": Range(1, 100, integer=True), "radius": Range(0.0, 10.0, positive=True), "max_spread": Range(0.0, 1.0, positive=True)}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._sensing: TrunkSensing | None = None
        self._seen: list[TrunkDetection] = []
        self._frames = 0
        self._started = 0.0

    def initialise(self) -> None:
        if self._sensing is None:
            self._sensing = sensing_from_ports(self, relaxed=True)
        self._seen, self._frames, self._started = [], 0, self.context.now()

    def update(self) -> Status:
        assert self._sensing is not None
        detections = self._sensing.poll()
        if detections is not None:
            self._seen.extend(detections)
            self._frames += 1
            self.context.show("detections", detections)
        frames = int(self.get_input("frames"))
        if self._frames < frames and self.context.now() - self._started < float(self.get_input("timeout")):
            self.feedback_message = f"looking with relaxed thresholds: frame {self._frames}/{frames}"
            return Status.RUNNING
        cluster: ClusterFilter = self.get_input("filter")
        x, y = self.get_input("expected")
        radius = look_radius(self)
        members = trunk_at([(d.x, d.y) for d in self._seen], (x, y), radius, float(self.get_input("max_spread")), cluster.min_hits + 1)
        confirmed = feed_filter(self, cluster, [self._seen[i] for i in members]) if members else cluster.confirmed()
        self._set_output("tracks", confirmed)
        near = sum(1 for d in self._seen if math.hypot(d.x - x, d.y - y) <= radius)
        self.feedback_message = (
            f"a trunk at ({x:.2f}, {y:.2f}): {len(members)} detection(s) in {self._frames} frame(s)"
            if members
            else f"no trunk at ({x:.2f}, {y:.2f}): {near} scattered detection(s) in {self._frames} frame(s)"
        )
        return Status.SUCCESS


class SelectGapVine(MissionLeaf):
    """The unhandled confirmed vine nearest the gap's expected position, within ``radius``; FAILURE when there is none."""

    INPUT_PORTS = {
        "expected": PortInformation(tuple, description="where the row's spacing expects the vine (NextGap)"),
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines"),
        "book": PortInformation(VineBook, description="the row's vine book: handled vines are never chosen"),
        "row": PortInformation(
            RowLine, required=False, description="the working row line: a row post in line with a handled vine is no vine (absent: only same_vine_radius counts)"
        ),
        "radius": PortInformation(float, description="a vine this close (metres) to the expected position fills the gap (no farther than the filter's window)", default_value=0.3),
        "filter": PortInformation(
            ClusterFilter, required=False, description="the row's clustering filter: its window, narrowed to the spacing, bounds the radius (absent: radius alone)"
        ),
        **SAME_VINE_PORTS,
    }
    OUTPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine found in the gap"),
    }
    PORT_RANGES = {"radius": Range(0.0, 10.0, positive=True), **SAME_VINE_RANGES}

    def update(self) -> Status:
        x, y = self.get_input("expected")
        book: VineBook = self.get_input("book")
        handled = book.handled_ids()
        tracks: list[VineTrack] = self.get_input("tracks")
        row: RowLine | None = self.optional_input("row")
        in_line = in_line_reach(self, book, tracks, row)
        seen_twice = tracks_near(tracks, book.found(tracks), float(self.get_input("same_vine_radius"))) | same_trunk_ids(tracks, handled, 0.0, row, in_line)
        radius = look_radius(self)
        candidates = [t for t in tracks if t.id not in handled and t.id not in seen_twice and math.hypot(t.x - x, t.y - y) <= radius]
        if not candidates:
            self.feedback_message = f"no vine found in the gap at ({x:.2f}, {y:.2f})"
            return Status.FAILURE
        vine = min(candidates, key=lambda t: math.hypot(t.x - x, t.y - y))
        self._set_output("vine", vine)
        self.context.show("current_vine", vine)
        self.feedback_message = f"vine {vine.id} found in the gap at ({vine.x:.2f}, {vine.y:.2f})"
        return Status.SUCCESS


class RealignTracks(MissionLeaf):
    """Move the row's tracks by the rigid motion that carries its confirmed vines onto the trunks seen now; FAILURE when none pairs up.

    The walks since the filter was last aligned (``aligned_at``; the look ahead past the
    row's end and back down it to a gap: metres, with no landmark) drifted the map by
    what the learned ``stride`` predicts for them, often more than half a spacing: the
    tracks are moved by that first and then fitted, so each vine pairs with its own trunk
    and not its neighbour. With no fit the prediction alone is applied.
    """

    INPUT_PORTS = {
        **DETECTOR_PORTS,
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter: its tracks are moved"),
        "frames": PortInformation(int, description="new frames looked at", default_value=3),
        "max_range": PortInformation(float, description="trunks farther than this from the base (metres) are not used: far depth is noisy", default_value=3.0),
        "match_radius": PortInformation(
            float, description="a confirmed vine pairs with a trunk seen now within this distance (metres) of where the stride puts it: the drift it can take up", default_value=0.5
        ),
        "timeout": PortInformation(float, description="mission seconds for the frames", default_value=15.0),
        "expected": PortInformation(tuple, required=False, description="a point in the tracks' frame (the gap's expected position, NextGap): carried along with them"),
        "stride": PortInformation(StrideScale, required=False, description="the stride scale learned on the row's walks (absent: the walks are taken as counted)"),
        "aligned_at": PortInformation(tuple, required=False, description="where the robot stood (odometry x, y) when the filter was last aligned (CheckArrival)"),
    }
    OUTPUT_PORTS = {
        "expected_after": PortInformation(tuple, description="``expected`` moved with the tracks: where the gap's vine is expected among the trunks seen now"),
        "realigned_at": PortInformation(tuple, description="where the robot stands (odometry x, y) now that the filter is aligned (wire to aligned_at's key)"),
    }
    PORT_RANGES = {"frames": Range(1, 100, integer=True), "max_range": Range(0.0, 50.0, positive=True), "match_radius": Range(0.0, 5.0, positive=True)}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._batch: FrameBatch | None = None
        self._started = 0.0

    def initialise(self) -> None:
        self._batch = None
        self._started = self.context.now()

    def _predicted(self, pose: Pose2D) -> np.ndarray:
        """The drift the stride predicts for the walks since the filter was aligned (zero without either)."""
        stride = self.optional_input("stride")
        if not isinstance(stride, StrideScale) or not self.blackboard_client.exists("aligned_at"):
            return np.zeros(2)
        x, y = self.get_input("aligned_at")
        return np.array(stride.drift((pose.x - x, pose.y - y)))

    def _move(self, tracks: ClusterFilter, rotation: np.ndarray, shift: np.ndarray, pose: Pose2D) -> None:
        tracks.transform(rotation.tolist(), shift.tolist())
        if self.blackboard_client.exists("expected"):
            after = rotation @ np.asarray(self.get_input("expected"), float) + shift
            self._set_output("expected_after", (float(after[0]), float(after[1])))
        self._set_output("realigned_at", (pose.x, pose.y))

    def update(self) -> Status:
        if self._batch is None:
            self._batch = frame_batch(self, float(self.get_input("max_range")), relax=False)
        pose = self.context.robot.base_pose()
        points = self._batch.poll(pose)
        if points is None:
            if self.context.now() - self._started >= float(self.get_input("timeout")):
                self.feedback_message = "no frames to realign with"
                return Status.FAILURE
            self.feedback_message = "looking at the row"
            return Status.RUNNING
        tracks: ClusterFilter = self.get_input("filter")
        predicted = self._predicted(pose)
        known = [(t.x + predicted[0], t.y + predicted[1]) for t in tracks.confirmed()]
        fit = fit_matched(known, points, float(self.get_input("match_radius")))
        if fit is None:
            if predicted.any():
                self._move(tracks, np.eye(2), predicted, pose)
            self.feedback_message = f"none of the {len(points)} trunk(s) seen is a confirmed vine: tracks moved by the predicted drift only ({np.hypot(*predicted) * 100:.0f} cm)"
            return Status.FAILURE
        src, _, rotation, shift = fit
        self._move(tracks, rotation, rotation @ predicted + shift, pose)
        before = src - predicted
        moved = float(np.max(np.hypot(*(src @ rotation.T + shift - before).T)))
        self.emit(Realigned(vines=len(src), moved_m=moved))
        self.feedback_message = f"tracks realigned on {len(src)} vine(s), moved up to {moved * 100:.0f} cm"
        return Status.SUCCESS
