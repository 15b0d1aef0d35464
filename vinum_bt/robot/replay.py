"""Bag replay: the robot port played back from a recorded rosbag2 (MCAP or sqlite3).

:class:`ReplayRobot` reads a bag of a robot's camera, depth, camera_info, tf and
odometry (as recorded on HyQReal, or written by :mod:`vinum_bt.robot.ros2.simbag`)
and serves it through the robot port, on the bag's own time. The runner drives it
like the simulator (it is :class:`~vinum_bt.robot.interface.Steppable`):
``advance(dt)`` plays the next ``dt`` seconds of the bag, ``frame()`` is the newest
colour+depth+camera_info set (approximate-time synced) with ``T_map_camera`` from
tf at the image stamp, and ``base_pose()`` is ``base_link`` in ``map`` from tf (or
the newest odometry when the bag has no map->base_link chain).

A recording cannot be steered, so the tasks say honestly what they can:

* ``navigate(goal)`` stays ACTIVE (feedback: the recorded robot's distance to the
  goal) and SUCCEEDS when the *recorded* robot comes within
  ``navigation.arrive_tolerance`` of the goal, with a result message saying so; it
  FAILS with "the recording ends before the robot reached the goal" at the end of
  the bag. Replaying a recorded mission thus checks the tree's goals against where
  the robot really went.
* ``prune(vine)`` SUCCEEDS at once with ``dry_run: True`` and the message
  "replay has no arm: nothing was cut".

:meth:`ReplayRobot.frames` yields every synced frame of the bag in order, for the
offline tools (``vinum detect --bag``).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from vinum_bt.errors import Position, VinumError
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import ClosesOnExit, PruneRequest
from vinum_bt.robot.profile import RobotProfile, load_profile
from vinum_bt.robot.ros2 import mapping as m
from vinum_bt.robot.ros2.config import Ros2Config, load_ros2_config
from vinum_bt.robot.ros2.sync import ApproximateSync
from vinum_bt.robot.ros2.tf import TransformTree
from vinum_bt.robot.ros2.types import jazzy_typestore
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D

__all__ = ["ReplayRobot", "ReplayClock", "make_replay_robot", "find_topic"]


class ReplayClock:
    """The bag's time in seconds (message stamps); starts at the bag's first message."""

    def __init__(self, start: float) -> None:
        self.t = start

    def now(self) -> float:
        return self.t


def find_topic(bag_topics: list[str], relative: str) -> str | None:
    """The bag topic that a relative name means: ``/name`` or ``/<namespace>/name``."""
    name = relative.lstrip("/")
    exact = f"/{name}"
    if exact in bag_topics:
        return exact
    matches = [t for t in bag_topics if t.endswith(f"/{name}")]
    return matches[0] if len(matches) == 1 else None


class ReplayRobot(ClosesOnExit):
    """The robot port over a recorded bag (see the module docstring for the task semantics)."""

    def __init__(self, bag: str | Path, profile: RobotProfile, config: Ros2Config) -> None:
        self.bag = Path(bag)
        self.profile = profile
        self.config = config
        if not self.bag.exists():
            raise VinumError(f"bag not found: {self.bag}", where=Position(str(self.bag)), hint="give a rosbag2 folder, .mcap or .db3 file")
        try:
            self._reader = AnyReader([self.bag], default_typestore=jazzy_typestore())
            self._reader.open()
        except Exception as exc:  # rosbags raises several unrelated types for unreadable bags
            raise VinumError(f"cannot read bag {self.bag}: {exc}", where=Position(str(self.bag)), hint="is it a rosbag2 (MCAP or sqlite3)?") from None
        topics = sorted(self._reader.topics)
        self._kinds: dict[str, str] = {}
        for kind, param in (
            ("colour", "camera.colour_topic"),
            ("depth", "camera.depth_topic"),
            ("info", "camera.info_topic"),
            ("tf", "tf_topic"),
            ("tf_static", "tf_static_topic"),
            ("odom", "odom_topic"),
        ):
            found = find_topic(topics, config.topic(param))
            if found is not None:
                self._kinds[found] = kind
            elif kind in ("colour", "depth", "info"):
                raise VinumError(
                    f"bag {self.bag} has no {kind} topic '{config.topic(param)}' (topics: {', '.join(topics) or 'none'})",
                    where=Position(config.source),
                    hint=f"set {param} in the robot's ROS 2 interface file, or pick another --profile",
                )
        if not {"tf", "odom"} & set(self._kinds.values()):
            raise VinumError(
                f"bag {self.bag} has neither tf '{config.topic('tf_topic')}' nor odometry '{config.topic('odom_topic')}': no base pose",
                where=Position(config.source),
                hint="record tf (and tf_static) or odometry with the camera",
            )
        self._connections = [c for c in self._reader.connections if c.topic in self._kinds]
        self._messages = self._reader.messages(connections=self._connections)
        self._pending: tuple[Any, int, bytes] | None = None
        self.start_time = self._reader.start_time * 1e-9
        self.end_time = self._reader.end_time * 1e-9
        self.clock = ReplayClock(self.start_time)
        self._tf = TransformTree(cache_time=30.0, tolerance=0.1)
        self._sync = ApproximateSync(("colour", "depth", "info"), float(config["camera.sync_slop"]))
        self._frame: RGBDFrame | None = None
        self._odom_pose: Pose2D | None = None
        self._tasks: list[tuple[ManualTask, Pose2D]] = []
        self.finished = False
        self.skipped_frames = 0

    # ------------------------------------------------------------ playback

    def _next(self) -> tuple[Any, int, bytes] | None:
        if self._pending is None:
            self._pending = next(self._messages, None)
            if self._pending is None:
                self.finished = True
        return self._pending

    def _play_until(self, t: float) -> RGBDFrame | None:
        """Feed every message stamped (in the bag) at or before ``t``; returns the last new frame."""
        new_frame = None
        while (item := self._next()) is not None and item[1] * 1e-9 <= t:
            self._pending = None
            frame = self._handle(*item)
            if frame is not None:
                new_frame = frame
        return new_frame

    def _handle(self, connection: Any, _timestamp: int, raw: bytes) -> RGBDFrame | None:
        kind = self._kinds[connection.topic]
        msg: Any = self._reader.deserialize(raw, connection.msgtype)  # a rosbags message dataclass
        if kind in ("tf", "tf_static"):
            for tf in msg.transforms:
                stamp = m.stamp_to_seconds(tf.header.stamp)
                self._tf.add(tf.header.frame_id, tf.child_frame_id, m.transform_to_matrix(tf.transform), stamp, static=kind == "tf_static")
            return None
        if kind == "odom":
            self._odom_pose = m.odometry_to_pose2d(msg)
            return None
        matched = self._sync.add(kind, m.stamp_to_seconds(msg.header.stamp), msg)
        if matched is None:
            return None
        colour = matched["colour"]
        stamp = m.stamp_to_seconds(colour.header.stamp)
        try:
            T = self._tf.lookup(self.config["frames.map"], colour.header.frame_id, stamp)
        except LookupError:
            self.skipped_frames += 1  # no tf for this image (yet): a live adapter would drop it too
            return None
        self._frame = m.rgbd_frame(colour, matched["depth"], matched["info"], T)
        return self._frame

    def frames(self) -> Iterator[RGBDFrame]:
        """Every synced frame left in the bag, in order (moves the replay clock along)."""
        while (item := self._next()) is not None:
            self.clock.t = max(self.clock.t, item[1] * 1e-9)
            frame = self._play_until(self.clock.t)
            if frame is not None:
                yield frame

    # ------------------------------------------------------------ robot port

    def advance(self, dt: float) -> None:
        """Play the next ``dt`` seconds of the bag and update the navigate tasks."""
        self.clock.t += dt
        self._play_until(self.clock.t)
        self._update_tasks()

    def frame(self) -> RGBDFrame | None:
        return self._frame

    def _recorded_pose(self) -> Pose2D | None:
        c = self.config
        try:
            T = self._tf.lookup(c["frames.map"], c["frames.base"], None)
        except LookupError:
            return self._odom_pose
        return Pose2D(float(T[0, 3]), float(T[1, 3]), float(np.arctan2(T[1, 0], T[0, 0])))

    def base_pose(self) -> Pose2D:
        """The recorded ``base_link`` in ``map`` now (the origin until the bag gives one)."""
        pose = self._recorded_pose()
        return pose if pose is not None else Pose2D(0.0, 0.0, 0.0)

    def _update_tasks(self) -> None:
        here = self._recorded_pose()
        if here is None:
            return
        tolerance = float(self.config["navigation.arrive_tolerance"])
        for task, goal in list(self._tasks):
            if task.status().done:
                self._tasks.remove((task, goal))
                continue
            distance = here.distance_to(goal)
            task.set_active(distance_remaining=distance, pose=here)
            if distance <= tolerance:
                task.finish(TaskStatus.SUCCEEDED, 0, f"the recorded robot reached the goal at t={self.clock.now():.2f} s", replay=True)
            elif self.finished:
                task.finish(TaskStatus.FAILED, 1, "the recording ends before the robot reached the goal (replay cannot move it)", replay=True)

    def navigate(self, goal: Pose2D) -> ManualTask:
        for task, _ in self._tasks:
            task.cancel()  # a new goal pre-empts the previous one
        task = ManualTask()
        self._tasks = [(t, g) for t, g in self._tasks if not t.status().done] + [(task, goal)]
        self._update_tasks()
        return task

    def prune(self, vine: PruneRequest) -> ManualTask:
        task = ManualTask()
        task.finish(TaskStatus.SUCCEEDED, 0, "replay has no arm: nothing was cut", dry_run=True, vine_id=vine.vine_id)
        return task

    def halt(self) -> None:
        for task, _ in self._tasks:
            task.cancel()
        self._tasks = []

    def close(self) -> None:
        """Close the bag."""
        self._reader.close()


def make_replay_robot(bag: Path, profile: RobotProfile | str | Path, ros2_config: str | Path | None = None) -> ReplayRobot:
    """A :class:`ReplayRobot` over ``bag``, reading its topics from the profile's ROS 2 file.

    ``profile`` is a loaded profile or a built-in name/path; ``ros2_config`` names or
    points to the interface file; default: ``config/ros2/<profile.name>.yaml``.
    """
    if not isinstance(profile, RobotProfile):
        profile = load_profile(profile)
    config = load_ros2_config(ros2_config if ros2_config is not None else profile.name)
    return ReplayRobot(bag, profile, config)
