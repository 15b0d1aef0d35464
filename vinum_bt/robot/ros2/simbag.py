"""Write rosbag2 recordings of RGB-D frames the way a robot's camera driver publishes them.

:class:`RgbdBagWriter` turns :class:`~vinum_bt.robot.frames.RGBDFrame` s and base
poses into the topics a real robot records, in the robot's encodings (from its
``config/ros2/<robot>.yaml``: D435 ``rgb8`` + ``16UC1`` millimetres, ZED ``bgra8`` +
``32FC1`` metres):

* colour Image, aligned depth Image and CameraInfo, all stamped with the frame stamp,
* ``tf``: ``odom -> base_link`` at every frame and odometry sample,
* ``tf_static``: ``map -> odom`` (identity) and ``base_link -> camera`` (once),
* ``odom``: nav_msgs/Odometry.

:func:`write_sim_bag` drives any steppable robot (the simulator) through a list of
waypoints and records it: these are the bags bag replay, ``vinum detect --bag`` and
the tests read. Bags are rosbag2 directories in MCAP (default) or sqlite3 storage,
written with ``rosbags``, so ``ros2 bag play`` plays them too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from tqdm import tqdm

from vinum_bt.errors import VinumError
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import Robot, Steppable
from vinum_bt.robot.ros2 import mapping as m
from vinum_bt.robot.ros2.config import Ros2Config
from vinum_bt.robot.ros2.tf import make_transform
from vinum_bt.robot.ros2.types import TypestoreFactory
from vinum_bt.types import Pose2D

__all__ = ["RgbdBagWriter", "write_sim_bag", "absolute", "pose_matrix"]

_STORAGE = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


def absolute(topic: str) -> str:
    """A relative topic name as recorded from the root namespace (``odom`` -> ``/odom``)."""
    return topic if topic.startswith("/") else f"/{topic}"


def pose_matrix(pose: Pose2D) -> np.ndarray:
    """The 4x4 ``T_map_base`` of a planar base pose."""
    return make_transform(np.array([pose.x, pose.y, 0.0]), pose.quaternion())


class RgbdBagWriter:
    """Records frames and base poses as a robot's camera, tf and odometry topics."""

    def __init__(self, path: str | Path, config: Ros2Config, storage: str = "mcap") -> None:
        if storage not in _STORAGE:
            raise VinumError(f"unknown bag storage {storage!r}", hint="use mcap or sqlite3")
        path = Path(path)
        if path.exists():
            raise VinumError(f"{path} exists already", hint="choose a new bag path; rosbag2 never overwrites")
        self.config = config
        self.make = TypestoreFactory()
        self._writer = Writer(path, version=Writer.VERSION_LATEST, storage_plugin=_STORAGE[storage])
        self._writer.open()
        self._conns: dict[str, Any] = {}
        self._static_done = False
        self.path = path
        self.frames = 0

    def _write(self, topic: str, typename: str, message: Any, t: float) -> None:
        topic = absolute(topic)
        conn = self._conns.get(topic)
        if conn is None:
            conn = self._conns[topic] = self._writer.add_connection(topic, typename, typestore=self.make.store)
        self._writer.write(conn, int(round(t * 1e9)), self.make.serialize(message, typename))

    def _tf(self, topic: str, transforms: list[Any], t: float) -> None:
        self._write(topic, "tf2_msgs/msg/TFMessage", self.make("tf2_msgs/msg/TFMessage", transforms=transforms), t)

    def write_pose(self, base: Pose2D, t: float) -> None:
        """Record the base pose at ``t`` as odometry and the ``odom -> base_link`` transform."""
        c = self.config
        tf = m.transform_stamped_msg(self.make, pose_matrix(base), c["frames.odom"], c["frames.base"], t)
        self._tf(c["tf_topic"], [tf], t)
        self._write(c["odom_topic"], "nav_msgs/msg/Odometry", m.odometry_msg(self.make, base, t, c["frames.odom"], c["frames.base"]), t)

    def write_frame(self, frame: RGBDFrame, base: Pose2D) -> None:
        """Record one frame, taken when the base (as the robot believed) was at ``base``.

        The base pose itself is recorded by :meth:`write_pose` (call it for ``frame.stamp``
        too); ``base`` here only fixes the static ``base -> camera`` transform.
        """
        c, make, t = self.config, self.make, frame.stamp
        camera = c["frames.camera"]
        if not self._static_done:
            T_base_camera = np.linalg.inv(pose_matrix(base)) @ frame.T_map_camera
            self._tf(
                c["tf_static_topic"],
                [
                    m.transform_stamped_msg(make, np.eye(4), c["frames.map"], c["frames.odom"], t),
                    m.transform_stamped_msg(make, T_base_camera, c["frames.base"], camera, t),
                ],
                t,
            )
            self._static_done = True
        height, width = frame.shape
        self._write(c["camera.colour_topic"], "sensor_msgs/msg/Image", m.rgb_to_image(make, frame.rgb, c["camera.colour_encoding"], t, camera), t)
        self._write(c["camera.depth_topic"], "sensor_msgs/msg/Image", m.depth_to_image(make, frame.depth, c["camera.depth_encoding"], t, camera), t)
        info = m.intrinsics_to_camera_info(make, frame.K, frame.distortion, width, height, t, camera)
        self._write(c["camera.info_topic"], "sensor_msgs/msg/CameraInfo", info, t)
        self.frames += 1

    def close(self) -> None:
        """Finish the bag (writes its metadata.yaml)."""
        self._writer.close()


def write_sim_bag(
    robot: Robot,
    path: str | Path,
    waypoints: Sequence[Pose2D],
    config: Ros2Config,
    *,
    rate_hz: float = 10.0,
    frame_every: int = 1,
    max_time: float = 600.0,
    storage: str = "mcap",
    progress: bool = True,
    on_frame: Callable[[RGBDFrame], None] | None = None,
) -> Path:
    """Walk ``robot`` through ``waypoints`` in turn and record its camera, tf and odometry.

    The robot must be :class:`Steppable` (the simulator). The base pose is recorded at
    every step of ``1 / rate_hz`` seconds, and every ``frame_every``-th new camera frame
    with it (a frame is paired with the pose recorded at its own stamp). Stops at the
    last waypoint, or after ``max_time`` seconds. ``on_frame`` sees every recorded frame
    as the live robot gave it (a tap for comparing live and replayed runs). Returns the
    bag path.
    """
    if not isinstance(robot, Steppable):
        raise VinumError("only a simulated (steppable) robot can be recorded to a bag this way", hint="use --robot sim")
    if not waypoints:
        raise VinumError("no waypoints to walk through", hint="give at least one pose")
    writer = RgbdBagWriter(path, config, storage)
    dt = 1.0 / rate_hz
    start = robot.clock.now()
    poses: dict[int, Pose2D] = {}  # ns stamp -> believed base pose, to pair frames with their pose
    last_stamp: float | None = None
    new_frames = 0

    def sample() -> None:
        nonlocal last_stamp, new_frames
        now = robot.clock.now()
        poses[int(round(now * 1e9))] = robot.base_pose()
        writer.write_pose(poses[int(round(now * 1e9))], now)
        frame = robot.frame()
        if frame is None or frame.stamp == last_stamp:
            return
        last_stamp = frame.stamp
        new_frames += 1
        base = poses.get(int(round(frame.stamp * 1e9)))
        if base is not None and new_frames % frame_every == 0:
            writer.write_frame(frame, base)
            if on_frame is not None:
                on_frame(frame)

    try:
        sample()
        with tqdm(total=len(waypoints), desc="recording", unit="goal", disable=not progress) as bar:
            for goal in waypoints:
                task = robot.navigate(goal)
                while not task.status().done and robot.clock.now() - start < max_time:
                    robot.advance(dt)
                    sample()
                bar.update(1)
    finally:
        writer.close()
    return writer.path
