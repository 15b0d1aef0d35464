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
* the tree walks there (``NavigateTo``); ``RealignTracks`` moves the row's tracks onto
  the vines seen from there (a rigid fit of the confirmed vines to the trunks seen:
  the walk back down the row drifts the robot's map frame by decimetres, and detections
  made in it would otherwise start duplicates of vines already handled); then it detects
  with relaxed thresholds (``DetectTrunks`` with ``relaxed``: the whole bark range,
  smaller blobs);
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
from behaviours.correction import FrameBatch
from behaviours.detect import DETECTOR_PORTS, sensing_from_ports
from vinum_bt.events import GapRelook, Realigned
from vinum_bt.geometry.arrival import fit_matched
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.next_vine import tracks_near
from vinum_bt.geometry.row_gaps import gap_view_pose, suspected_missing
from vinum_bt.geometry.viewing import half_fov
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import Pose2D, RowLine, VineTrack
from vinum_bt.validate import Range

__all__ = ["NextGap", "RealignTracks", "SelectGapVine"]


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
        "max_looks": PortInformation(int, description="gaps looked at again per row at most", default_value=4),
        "offset_d": PortInformation(float, description="distance d (metres) from trunk to arm base; 0 uses the robot profile's", default_value=0.0),
        "view_margin": PortInformation(float, description="the expected position stays this far (radians) inside the camera's horizontal field of view", default_value=0.2),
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
        found = book.found(self.get_input("tracks") if self.blackboard_client.exists("tracks") else ())
        spacing = float(self.get_input("spacing"))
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
            self.emit(GapRelook(expected=point, goal=goal))
            self.feedback_message = f"looking again at the gap at ({point[0]:.2f}, {point[1]:.2f}) from ({goal.x:.2f}, {goal.y:.2f})"
            return Status.SUCCESS
        self.feedback_message = "no gap left to look at"
        return Status.FAILURE


class SelectGapVine(MissionLeaf):
    """The unhandled confirmed vine nearest the gap's expected position, within ``radius``; FAILURE when there is none."""

    INPUT_PORTS = {
        "expected": PortInformation(tuple, description="where the row's spacing expects the vine (NextGap)"),
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines"),
        "book": PortInformation(VineBook, description="the row's vine book: handled vines are never chosen"),
        "radius": PortInformation(float, description="a vine this close (metres) to the expected position fills the gap", default_value=0.3),
        "same_vine_radius": PortInformation(float, description="a vine this close (metres) to a handled one is the same trunk seen twice", default_value=0.4),
    }
    OUTPUT_PORTS = {
        "vine": PortInformation(VineTrack, description="the vine found in the gap"),
    }
    PORT_RANGES = {"radius": Range(0.0, 10.0, positive=True), "same_vine_radius": Range(0.0, 10.0)}

    def update(self) -> Status:
        x, y = self.get_input("expected")
        book: VineBook = self.get_input("book")
        handled = book.handled_ids()
        tracks: list[VineTrack] = self.get_input("tracks")
        seen_twice = tracks_near(tracks, book.found(tracks), float(self.get_input("same_vine_radius")))
        candidates = [t for t in tracks if t.id not in handled and t.id not in seen_twice and math.hypot(t.x - x, t.y - y) <= float(self.get_input("radius"))]
        if not candidates:
            self.feedback_message = f"no vine found in the gap at ({x:.2f}, {y:.2f})"
            return Status.FAILURE
        vine = min(candidates, key=lambda t: math.hypot(t.x - x, t.y - y))
        self._set_output("vine", vine)
        self.context.show("current_vine", vine)
        self.feedback_message = f"vine {vine.id} found in the gap at ({vine.x:.2f}, {vine.y:.2f})"
        return Status.SUCCESS


class RealignTracks(MissionLeaf):
    """Move the row's tracks by the rigid motion that carries its confirmed vines onto the trunks seen now; FAILURE when none pairs up."""

    INPUT_PORTS = {
        **DETECTOR_PORTS,
        "filter": PortInformation(ClusterFilter, description="the row's clustering filter: its tracks are moved"),
        "frames": PortInformation(int, description="new frames looked at", default_value=3),
        "max_range": PortInformation(float, description="trunks farther than this from the base (metres) are not used: far depth is noisy", default_value=3.0),
        "match_radius": PortInformation(
            float, description="a confirmed vine pairs with a trunk seen now within this distance (metres): the drift it can take up", default_value=0.5
        ),
        "timeout": PortInformation(float, description="mission seconds for the frames", default_value=15.0),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    PORT_RANGES = {"frames": Range(1, 100, integer=True), "max_range": Range(0.0, 50.0, positive=True), "match_radius": Range(0.0, 5.0, positive=True)}

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._batch: FrameBatch | None = None
        self._started = 0.0

    def initialise(self) -> None:
        self._batch = None
        self._started = self.context.now()

    def update(self) -> Status:
        if self._batch is None:
            self._batch = FrameBatch(sensing_from_ports(self), int(self.get_input("frames")), float(self.get_input("max_range")))
        points = self._batch.poll(self.context.robot.base_pose())
        if points is None:
            if self.context.now() - self._started >= float(self.get_input("timeout")):
                self.feedback_message = "no frames to realign with"
                return Status.FAILURE
            self.feedback_message = "looking at the row"
            return Status.RUNNING
        tracks: ClusterFilter = self.get_input("filter")
        known = [(t.x, t.y) for t in tracks.confirmed()]
        fit = fit_matched(known, points, float(self.get_input("match_radius")))
        if fit is None:
            self.feedback_message = f"none of the {len(points)} trunk(s) seen is a confirmed vine: tracks left where they are"
            return Status.FAILURE
        src, _, rotation, shift = fit
        tracks.transform(rotation.tolist(), shift.tolist())
        moved = float(np.max(np.hypot(*(src @ rotation.T + shift - src).T)))
        self.emit(Realigned(vines=len(src), moved_m=moved))
        self.feedback_message = f"tracks realigned on {len(src)} vine(s), moved up to {moved * 100:.0f} cm"
        return Status.SUCCESS
