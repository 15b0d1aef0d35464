"""Record a trial as a ROS 2 MCAP file: open it in Foxglove, play it with ``ros2 bag play``.

:class:`McapRecorder` is an event-stream subscriber (``events.subscribe(recorder)``)
plus a tap on the robot's camera. It writes one MCAP file (``profile: ros2``,
``ros2msg`` schemas, CDR messages: the layout rosbag2's MCAP storage writes, so
``ros2 bag play OUT.mcap``, rosbags and ``mcap-ros2-support`` all read it) with:

================================  =============================  =====================================
topic                             type                           what
================================  =============================  =====================================
``/vinum/camera/image/compressed`` sensor_msgs/CompressedImage   colour frames (JPEG), decimated
``/vinum/camera/camera_info``     sensor_msgs/CameraInfo         their calibration
``/tf``                           tf2_msgs/TFMessage             map->base_link every tick, map->camera
``/vinum/detections``             visualization_msgs/MarkerArray each frame's trunk detections
``/vinum/tracks``                 visualization_msgs/MarkerArray vine tracks (cylinders + labels)
``/vinum/row``                    visualization_msgs/MarkerArray the fitted row line(s)
``/vinum/goals``                  visualization_msgs/MarkerArray every goal sent (red arrows)
``/vinum/achieved``               visualization_msgs/MarkerArray every pose arrived at (green arrows)
``/vinum/tree_status``            std_msgs/String                the tree after every tick (JSON)
``/vinum/events``                 std_msgs/String                every mission event (JSON)
================================  =============================  =====================================

Message log time is the run's clock (simulated or ROS time). Marker topics are
written only when their content changes; each message replaces the previous one
(DELETEALL first).

:class:`McapRecorder` is a :class:`vinum_bt.robot.trial_topics.TrialTopics`, which
holds what goes on each topic, once (the Foxglove live view,
:class:`vinum_bt.viz.foxglove.FoxgloveLive`, is another), so a live view and a
recording carry the same channels.

The recording is a must-deliver record: a write that fails (disk full, read-only)
raises :class:`~vinum_bt.errors.RecordError` naming the file and the cause, and the
run stops (``vinum run`` exits 3); what was written before is the file's content up
to its last complete chunk.

With ``raw`` (``vinum run --record trial.mcap --record-raw``) the trial also keeps
**every** frame as the robot's own camera driver publishes it, on the robot's topics
and in its encodings (``config/ros2/<robot>.yaml``: colour Image, aligned depth Image,
CameraInfo), with ``map -> camera`` on ``/tf`` at each frame's stamp. Such a trial,
simulated or from the robot, replays through the mission (``vinum run --robot replay
--bag trial.mcap``) and the offline tools (``vinum detect --bag trial.mcap``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mcap.writer import Writer as McapWriter

from vinum_bt.errors import RecordError, VinumError
from vinum_bt.robot.interface import Robot
from vinum_bt.robot.trial_topics import TrialTopics

__all__ = ["McapRecorder"]


class McapRecorder(TrialTopics):
    """:class:`TrialTopics` written to ``path`` (one .mcap file); call :meth:`close` at the end."""

    def __init__(self, path: str | Path, robot: Robot, **options: Any) -> None:
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise VinumError(f"recording path {self.path} must end in .mcap", hint="e.g. --record trial.mcap")
        if self.path.is_dir():
            raise VinumError(f"recording path {self.path} is a folder", hint="give a file name ending in .mcap")
        try:
            self._file = self.path.open("wb")
        except OSError as exc:
            raise VinumError(f"cannot write {self.path}: {exc}", hint="check the folder exists and is writable") from None
        super().__init__(robot, **options)
        self._writer = McapWriter(self._file)
        self._writer.start(profile="ros2", library="vinum_bt")

    def _register(self, topic: str, typename: str, msgdef: bytes) -> int:
        try:
            schema = self._writer.register_schema(name=typename, encoding="ros2msg", data=msgdef)
            return self._writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
        except OSError as exc:
            raise RecordError("the recording", str(self.path), exc) from exc

    def _emit(self, channel: int, stamp_ns: int, data: bytes, sequence: int) -> None:
        try:
            self._writer.add_message(channel, log_time=stamp_ns, publish_time=stamp_ns, data=data, sequence=sequence)
        except OSError as exc:
            raise RecordError("the recording", str(self.path), exc) from exc

    def close(self) -> None:
        """Finish the file (writes the MCAP summary and index); safe to call twice."""
        if self.closed:
            return
        self.closed = True
        try:
            try:
                self._writer.finish()
            finally:
                self._file.close()
        except OSError as exc:
            raise RecordError("the recording", str(self.path), exc) from exc
