"""The trial as ROS 2 topics: what ``--record`` writes to MCAP and ``--foxglove`` streams live.

:class:`TrialTopics` is an event-stream subscriber (plus a tap on the robot's camera)
that turns a trial into ROS 2 messages, ``ros2msg`` schemas and CDR, on the topics of
:data:`TOPICS` (the table is in :mod:`vinum_bt.robot.ros2.record`'s docstring); where
a message goes is a subclass's: :class:`vinum_bt.robot.ros2.record.McapRecorder` an
MCAP file, :class:`vinum_bt.viz.foxglove.FoxgloveLive` the Foxglove SDK's WebSocket
server. It lives here, beside the robot port rather than in the ROS 2 adapter, so
that both the recorder (``robot/ros2``) and the viewers (``viz/``, which never import
an adapter) may use it; it builds its messages with the ROS 2 adapter's pure message
mapping (``robot/ros2/mapping.py``, rosbags' typestore: no rclpy).

Message log time is the run's clock (simulated or ROS time). Marker topics are sent
only when their content changes; each message replaces the previous one (DELETEALL
first). With ``raw`` (the robot's ROS 2 interface) every camera frame is also sent as
the robot's own camera driver publishes it, on the robot's topics.
"""

from __future__ import annotations

import json
from typing import Any

import cv2
import numpy as np

from vinum_bt.events import Arrived, Event, GoalSent, MissionEvent, TickEvent, TreeEvent, jsonable
from vinum_bt.robot.interface import Robot
from vinum_bt.robot.ros2 import mapping as m
from vinum_bt.robot.ros2.config import Ros2Config
from vinum_bt.robot.ros2.simbag import absolute, pose_matrix
from vinum_bt.robot.ros2.types import TypestoreFactory
from vinum_bt.types import Pose2D, RowLine, TrunkDetection, VineTrack

__all__ = ["TOPICS", "TrialTopics"]

TOPICS = {
    "image": ("/vinum/camera/image/compressed", "sensor_msgs/msg/CompressedImage"),
    "info": ("/vinum/camera/camera_info", "sensor_msgs/msg/CameraInfo"),
    "tf": ("/tf", "tf2_msgs/msg/TFMessage"),
    "detections": ("/vinum/detections", "visualization_msgs/msg/MarkerArray"),
    "tracks": ("/vinum/tracks", "visualization_msgs/msg/MarkerArray"),
    "row": ("/vinum/row", "visualization_msgs/msg/MarkerArray"),
    "goals": ("/vinum/goals", "visualization_msgs/msg/MarkerArray"),
    "achieved": ("/vinum/achieved", "visualization_msgs/msg/MarkerArray"),
    "tree_status": ("/vinum/tree_status", "std_msgs/msg/String"),
    "events": ("/vinum/events", "std_msgs/msg/String"),
}
"""What the recorder writes: key -> (topic, ROS 2 type)."""


def _pose(value: Any) -> Pose2D | None:
    data = jsonable(value)
    if isinstance(data, dict) and isinstance(data.get("goal"), dict):  # an Approach
        data = data["goal"]
    if isinstance(data, dict) and {"x", "y"} <= set(data):
        return Pose2D(float(data["x"]), float(data["y"]), float(data.get("yaw") or 0.0))
    return None


def _tracks(value: Any) -> list[VineTrack]:
    out = []
    for t in jsonable(value) or []:
        if isinstance(t, dict) and {"id", "x", "y"} <= set(t):
            out.append(VineTrack(int(t["id"]), float(t["x"]), float(t["y"]), int(t.get("hits") or 0), float(t.get("spread") or 0.0), bool(t.get("confirmed"))))
    return out


def _rows(value: Any) -> list[RowLine]:
    data = jsonable(value)
    if isinstance(data, dict) and "working" in data:  # a geometry RowFit: every side found, and the centre
        candidates = list(data.get("lines") or [data["working"]]) + ([data["centre"]] if data.get("centre") else [])
    else:
        candidates = [data]
    return [RowLine(tuple(r["point"]), tuple(r["direction"])) for r in candidates if isinstance(r, dict) and r.get("point") and r.get("direction")]


def _detections(value: Any) -> list[TrunkDetection]:
    out = []
    for d in jsonable(value) or []:
        if isinstance(d, dict) and {"x", "y"} <= set(d):
            out.append(TrunkDetection(float(d.get("stamp") or 0.0), float(d["x"]), float(d["y"]), float(d.get("z") or 0.0)))
    return out


class TrialTopics:
    """Event subscriber turning a trial into ROS 2 messages on :data:`TOPICS`.

    Subclasses say where a message goes: :meth:`_register` a topic (its ROS 2 type and
    ``ros2msg`` definition) and :meth:`_emit` one CDR message on it. ``frame_period`` is
    the least time (seconds) between two JPEG camera frames; ``map_frame`` names the fixed
    frame markers and tf are in; ``raw`` (the robot's ROS 2 interface) also sends every
    frame raw on the robot's camera topics.
    """

    def __init__(
        self, robot: Robot, *, frame_period: float = 0.5, map_frame: str = "map", base_frame: str = "base_link", jpeg_quality: int = 85, raw: Ros2Config | None = None
    ) -> None:
        self.robot = robot
        self.make = TypestoreFactory()
        self.frame_period = frame_period
        self.map_frame = map_frame
        self.base_frame = base_frame
        self.jpeg_quality = jpeg_quality
        self._channels: dict[str, Any] = {}
        self.raw = raw
        self._topics = dict(TOPICS)
        if raw is not None:
            self._topics.update(
                {
                    "raw_colour": (absolute(raw["camera.colour_topic"]), "sensor_msgs/msg/Image"),
                    "raw_depth": (absolute(raw["camera.depth_topic"]), "sensor_msgs/msg/Image"),
                    "raw_info": (absolute(raw["camera.info_topic"]), "sensor_msgs/msg/CameraInfo"),
                }
            )
        self._last_raw_stamp: float | None = None
        self._sequence = 0
        self._tree: TreeEvent | None = None
        self._last_frame_stamp: float | None = None
        self._last: dict[str, Any] = {}
        self._goals: list[Pose2D] = []
        self._achieved: list[Pose2D] = []
        self.counts: dict[str, int] = {}
        self.closed = False

    # ------------------------------------------------------------ writing

    def _register(self, topic: str, typename: str, msgdef: bytes) -> Any:
        """Open ``topic`` for messages of ``typename``; returns the handle :meth:`_emit` takes."""
        raise NotImplementedError

    def _emit(self, channel: Any, stamp_ns: int, data: bytes, sequence: int) -> None:
        """Send one CDR message on a registered channel."""
        raise NotImplementedError

    def _channel(self, key: str) -> Any:
        if key not in self._channels:
            topic, typename = self._topics[key]
            msgdef, _ = self.make.store.generate_msgdef(typename, ros_version=2)
            self._channels[key] = self._register(topic, typename, msgdef.encode())
        return self._channels[key]

    def _write(self, key: str, message: Any, t: float) -> None:
        channel = self._channel(key)
        stamp = max(0, int(round(t * 1e9)))
        self._emit(channel, stamp, self.make.serialize(message, self._topics[key][1]), self._sequence)
        self._sequence += 1
        self.counts[key] = self.counts.get(key, 0) + 1

    def _markers(self, key: str, markers: list[Any], t: float) -> None:
        self._write(key, m.marker_array(self.make, markers, t, self.map_frame, clear=True), t)

    def _changed(self, key: str, value: Any) -> bool:
        data = json.dumps(jsonable(value), sort_keys=True, default=str)
        if self._last.get(key) == data:
            return False
        self._last[key] = data
        return True

    # ------------------------------------------------------------ subscriber

    def __call__(self, event: Event) -> None:
        if self.closed:
            return
        if isinstance(event, TreeEvent):
            self._tree = event
        elif isinstance(event, TickEvent):
            self._on_tick(event)
        elif isinstance(event, MissionEvent):
            self._on_mission(event)

    def _on_tick(self, tick: TickEvent) -> None:
        make, t = self.make, tick.t
        self._write("tree_status", m.string_msg(make, m.tree_snapshot(self._tree, tick)), t)
        pose = _pose(tick.mission.get("pose")) or self.robot.base_pose()
        base_tf = m.transform_stamped_msg(make, pose_matrix(pose), self.map_frame, self.base_frame, t)
        self._write("tf", make("tf2_msgs/msg/TFMessage", transforms=[base_tf]), t)
        shown = tick.mission
        if "tracks" in shown and self._changed("tracks", shown["tracks"]):
            self._markers("tracks", m.track_markers(make, _tracks(shown["tracks"]), self.map_frame, t), t)
        if "row" in shown and self._changed("row", shown["row"]):
            rows = [mk for i, row in enumerate(_rows(shown["row"])) for mk in m.row_markers(make, row, self.map_frame, t, marker_id=i)]
            self._markers("row", rows, t)
        if "detections" in shown and self._changed("detections", shown["detections"]):
            self._markers("detections", m.detection_markers(make, _detections(shown["detections"]), self.map_frame, t), t)
        self._tap_frame()

    def _tap_frame(self) -> None:
        frame = self.robot.frame()
        if frame is not None and self.raw is not None and frame.stamp != self._last_raw_stamp:
            self._last_raw_stamp = frame.stamp
            self._write_raw(frame)
        if frame is None or frame.stamp == self._last_frame_stamp:
            return
        if self._last_frame_stamp is not None and frame.stamp - self._last_frame_stamp < self.frame_period:
            return
        self._last_frame_stamp = frame.stamp
        make, t = self.make, frame.stamp
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            return
        image = make("sensor_msgs/msg/CompressedImage", header=m.header_msg(make, t, frame.frame_id), format="jpeg", data=np.frombuffer(jpeg.tobytes(), np.uint8))
        self._write("image", image, t)
        height, width = frame.shape
        self._write("info", m.intrinsics_to_camera_info(make, frame.K, frame.distortion, width, height, t, frame.frame_id), t)
        cam_tf = m.transform_stamped_msg(make, frame.T_map_camera, self.map_frame, frame.frame_id, t)
        self._write("tf", make("tf2_msgs/msg/TFMessage", transforms=[cam_tf]), t)

    def _write_raw(self, frame: Any) -> None:
        c, make, t = self.raw, self.make, frame.stamp
        assert c is not None
        cam_tf = m.transform_stamped_msg(make, frame.T_map_camera, self.map_frame, frame.frame_id, t)
        self._write("tf", make("tf2_msgs/msg/TFMessage", transforms=[cam_tf]), t)  # before the images: replay places them at once
        height, width = frame.shape
        self._write("raw_colour", m.rgb_to_image(make, frame.rgb, c["camera.colour_encoding"], t, frame.frame_id), t)
        self._write("raw_depth", m.depth_to_image(make, frame.depth, c["camera.depth_encoding"], t, frame.frame_id), t)
        self._write("raw_info", m.intrinsics_to_camera_info(make, frame.K, frame.distortion, width, height, t, frame.frame_id), t)

    def _on_mission(self, event: MissionEvent) -> None:
        t = event.t
        self._write("events", m.string_msg(self.make, event.to_dict()), t)
        if isinstance(event, GoalSent) and (goal := _pose(event.goal)) is not None:
            self._goals.append(goal)
            self._markers("goals", m.pose_markers(self.make, self._goals, self.map_frame, t, "goals"), t)
        elif isinstance(event, Arrived) and (pose := _pose(event.pose)) is not None:
            self._achieved.append(pose)
            self._markers("achieved", m.pose_markers(self.make, self._achieved, self.map_frame, t, "achieved"), t)
