"""ROS 2 messages <-> the mission's numpy arrays and types, as pure functions.

Everything vinum_bt sends to or receives from ROS 2 passes through here: the live
rclpy adapter, bag replay, the MCAP recorder and the sim->bag writer all call the
same functions, and the tests run every one of them through real Jazzy message
definitions and CDR (``rosbags``).

*Reading* functions take a message object and only read its fields by name, so they
work on rclpy messages and on rosbags messages alike. *Building* functions take a
``make`` callable, ``make(typename, **fields) -> message`` (unset fields take their
zero value): :class:`vinum_bt.robot.ros2.types.TypestoreFactory` offline, the
adapter's rclpy factory on a robot.

Conventions: colour is HxWx3 uint8 RGB; depth is HxW float32 metres with
NaN where invalid. The D435 sends ``16UC1`` millimetres with 0 meaning "no return";
the ZED sends ``32FC1`` metres with NaN/inf for no return. Poses are REP-105
(``base_link`` in ``map``), camera frames REP-103 optical frames.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Literal

import numpy as np

from vinum_bt.errors import VinumError
from vinum_bt.events import TickEvent, TreeEvent, jsonable
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import PruneRequest
from vinum_bt.robot.ros2.tf import make_transform, matrix_to_quaternion
from vinum_bt.tasks import TaskStatus
from vinum_bt.types import Pose2D, RowLine, TrunkDetection, VineTrack

__all__ = [
    "MessageFactory",
    "COLOUR_ENCODINGS",
    "DEPTH_ENCODINGS",
    "stamp_to_seconds",
    "time_msg",
    "duration_to_seconds",
    "header_msg",
    "image_to_rgb",
    "image_to_depth",
    "rgb_to_image",
    "depth_to_image",
    "camera_info_to_intrinsics",
    "intrinsics_to_camera_info",
    "transform_to_matrix",
    "transform_stamped_msg",
    "pose_to_pose2d",
    "odometry_to_pose2d",
    "pose_stamped_to_pose2d",
    "pose2d_to_pose_stamped",
    "odometry_msg",
    "rgbd_frame",
    "goal_status_to_task",
    "navigate_goal",
    "navigate_feedback_msg",
    "navigate_feedback",
    "navigate_result_msg",
    "navigate_result",
    "prune_goal",
    "prune_goal_request",
    "prune_feedback_msg",
    "prune_feedback",
    "prune_result_msg",
    "prune_result",
    "track_markers",
    "detection_markers",
    "row_markers",
    "pose_markers",
    "marker_array",
    "tree_snapshot",
    "string_msg",
]

MessageFactory = Callable[..., Any]
"""``make(typename, **fields) -> message``: builds a ROS message by its full type name."""

COLOUR_ENCODINGS: dict[str, tuple[int, tuple[int, int, int]]] = {
    # encoding -> (channels, indices of R, G, B)
    "rgb8": (3, (0, 1, 2)),
    "bgr8": (3, (2, 1, 0)),
    "rgba8": (4, (0, 1, 2)),
    "bgra8": (4, (2, 1, 0)),
}
DEPTH_ENCODINGS: dict[str, np.dtype] = {"16UC1": np.dtype(np.uint16), "32FC1": np.dtype(np.float32)}

_IMAGE = "sensor_msgs/msg/Image"
_NAV = "nav2_msgs/action/NavigateToPose"
_PRUNE = "vinum_interfaces/action/PruneVine"
_MARKER = "visualization_msgs/msg/Marker"

# ---------------------------------------------------------------- time, header


def stamp_to_seconds(stamp: Any) -> float:
    """A ``builtin_interfaces/Time`` as float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def duration_to_seconds(duration: Any) -> float:
    """A ``builtin_interfaces/Duration`` as float seconds."""
    return float(duration.sec) + 1e-9 * float(duration.nanosec)


def _sec_nsec(t: float) -> tuple[int, int]:
    sec = math.floor(t)
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return int(sec), nsec


def time_msg(make: MessageFactory, t: float, typename: str = "builtin_interfaces/msg/Time") -> Any:
    """Seconds as a ``builtin_interfaces/Time`` (or ``Duration`` with ``typename``)."""
    sec, nsec = _sec_nsec(t)
    return make(typename, sec=sec, nanosec=nsec)


def header_msg(make: MessageFactory, t: float, frame_id: str) -> Any:
    """A ``std_msgs/Header`` at ``t`` in ``frame_id``."""
    return make("std_msgs/msg/Header", stamp=time_msg(make, t), frame_id=frame_id)


# ---------------------------------------------------------------- images


def _unknown_encoding(encoding: str, known: Iterable[str], what: str) -> VinumError:
    return VinumError(
        f"{what} image has encoding {encoding!r}, which vinum_bt cannot read",
        hint=f"supported: {', '.join(known)}; set the camera driver to one of them (see config/ros2/*.yaml)",
    )


def _pixels(msg: Any, dtype: np.dtype, channels: int) -> np.ndarray:
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    raw = np.frombuffer(bytes(msg.data) if not isinstance(msg.data, np.ndarray) else msg.data.tobytes(), np.uint8)
    row_bytes = width * channels * dtype.itemsize
    if step < row_bytes or raw.size < step * height:
        raise VinumError(
            f"{msg.encoding} image of {width}x{height} holds {raw.size} bytes with step {step}; it needs at least {row_bytes} bytes per row",
            hint="the image message is truncated or its step/width fields are wrong",
        )
    rows = raw[: step * height].reshape(height, step)[:, :row_bytes]
    order: Literal[">", "<"] = ">" if bool(msg.is_bigendian) else "<"
    pixels = np.ascontiguousarray(rows).view(dtype.newbyteorder(order) if dtype.itemsize > 1 else dtype)
    return pixels.reshape(height, width, channels) if channels > 1 else pixels.reshape(height, width)


def image_to_rgb(msg: Any) -> np.ndarray:
    """A colour ``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8) as HxWx3 uint8 RGB."""
    encoding = str(msg.encoding).lower()
    if encoding not in COLOUR_ENCODINGS:
        raise _unknown_encoding(msg.encoding, COLOUR_ENCODINGS, "colour")
    channels, order = COLOUR_ENCODINGS[encoding]
    pixels = _pixels(msg, np.dtype(np.uint8), channels)
    return np.ascontiguousarray(pixels[:, :, list(order)])


def image_to_depth(msg: Any) -> np.ndarray:
    """A depth ``sensor_msgs/Image`` as HxW float32 metres, NaN where invalid.

    ``16UC1`` is millimetres with 0 = no return (RealSense); ``32FC1`` is metres with
    NaN/inf or non-positive = no return (ZED).
    """
    encoding = str(msg.encoding).upper()
    if encoding not in DEPTH_ENCODINGS:
        raise _unknown_encoding(msg.encoding, DEPTH_ENCODINGS, "depth")
    pixels = _pixels(msg, DEPTH_ENCODINGS[encoding], 1)
    if encoding == "16UC1":
        depth = pixels.astype(np.float32) * np.float32(0.001)
        depth[pixels == 0] = np.nan
        return depth
    depth = pixels.astype(np.float32)
    depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    return depth


def rgb_to_image(make: MessageFactory, rgb: np.ndarray, encoding: str, t: float, frame_id: str) -> Any:
    """HxWx3 uint8 RGB as a ``sensor_msgs/Image`` in ``encoding`` (alpha is 255)."""
    if encoding not in COLOUR_ENCODINGS:
        raise _unknown_encoding(encoding, COLOUR_ENCODINGS, "colour")
    channels, order = COLOUR_ENCODINGS[encoding]
    height, width = rgb.shape[:2]
    out = np.full((height, width, channels), 255, dtype=np.uint8)
    out[:, :, list(order)] = rgb[:, :, :3]
    return _image(make, out, encoding, t, frame_id)


def depth_to_image(make: MessageFactory, depth_m: np.ndarray, encoding: str, t: float, frame_id: str) -> Any:
    """HxW float metres (NaN invalid) as a ``16UC1`` (mm, 0 invalid) or ``32FC1`` (m) Image.

    ``16UC1`` rounds to the nearest millimetre; what it cannot hold (beyond 65.535 m)
    becomes 0, "no return", as on the camera itself.
    """
    if encoding not in DEPTH_ENCODINGS:
        raise _unknown_encoding(encoding, DEPTH_ENCODINGS, "depth")
    depth = np.asarray(depth_m, dtype=np.float64)
    if encoding == "16UC1":
        mm = np.where(np.isfinite(depth) & (depth > 0), np.round(depth * 1000.0), 0.0)
        pixels = np.where(mm > 65535, 0, mm).astype("<u2")  # beyond 65.535 m: no return
    else:
        pixels = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).astype("<f4")
    return _image(make, pixels, encoding, t, frame_id)


def _image(make: MessageFactory, pixels: np.ndarray, encoding: str, t: float, frame_id: str) -> Any:
    """An Image message of HxW or HxWxC little-endian ``pixels``, rows unpadded."""
    pixels = np.ascontiguousarray(pixels)
    return make(
        _IMAGE,
        header=header_msg(make, t, frame_id),
        height=pixels.shape[0],
        width=pixels.shape[1],
        encoding=encoding,
        is_bigendian=0,
        step=pixels.strides[0],
        data=np.frombuffer(pixels.tobytes(), np.uint8),
    )


# ---------------------------------------------------------------- calibration


def camera_info_to_intrinsics(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """``sensor_msgs/CameraInfo`` -> (K 3x3, the 5 plumb-bob coefficients k1 k2 p1 p2 k3)."""
    K = np.asarray(msg.k, dtype=float).reshape(3, 3)
    if K[0, 0] <= 0 or K[1, 1] <= 0:
        raise VinumError(
            f"camera_info for frame {msg.header.frame_id!r} has no focal length (K = {K.ravel().tolist()})",
            hint="the camera is not calibrated or publishes an empty CameraInfo",
        )
    d = np.zeros(5)
    coeffs = np.asarray(msg.d, dtype=float).ravel()[:5]
    d[: coeffs.size] = coeffs
    return K, d


def intrinsics_to_camera_info(make: MessageFactory, K: np.ndarray, distortion: np.ndarray, width: int, height: int, t: float, frame_id: str) -> Any:
    """A plumb-bob ``sensor_msgs/CameraInfo`` for intrinsics ``K`` (P = [K | 0], R = I)."""
    K = np.asarray(K, dtype=np.float64).reshape(3, 3)
    P = np.zeros((3, 4))
    P[:, :3] = K
    return make(
        "sensor_msgs/msg/CameraInfo",
        header=header_msg(make, t, frame_id),
        height=int(height),
        width=int(width),
        distortion_model="plumb_bob",
        d=np.asarray(distortion, dtype=np.float64).ravel()[:5].copy(),
        k=K.ravel().copy(),
        r=np.eye(3).ravel(),
        p=P.ravel(),
        roi=make("sensor_msgs/msg/RegionOfInterest"),
    )


# ---------------------------------------------------------------- transforms and poses


def transform_to_matrix(transform: Any) -> np.ndarray:
    """A ``geometry_msgs/Transform`` as the 4x4 ``T_parent_child``."""
    t, q = transform.translation, transform.rotation
    return make_transform(np.array([t.x, t.y, t.z]), (q.x, q.y, q.z, q.w))


def _quaternion_msg(make: MessageFactory, q: Sequence[float]) -> Any:
    return make("geometry_msgs/msg/Quaternion", x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def transform_stamped_msg(make: MessageFactory, T: np.ndarray, parent: str, child: str, t: float) -> Any:
    """The 4x4 ``T_parent_child`` as a ``geometry_msgs/TransformStamped``."""
    T = np.asarray(T, dtype=float)
    transform = make(
        "geometry_msgs/msg/Transform",
        translation=make("geometry_msgs/msg/Vector3", x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
        rotation=_quaternion_msg(make, matrix_to_quaternion(T[:3, :3])),
    )
    return make("geometry_msgs/msg/TransformStamped", header=header_msg(make, t, parent), child_frame_id=child, transform=transform)


def pose_to_pose2d(pose: Any) -> Pose2D:
    """A ``geometry_msgs/Pose`` projected to the plane (x, y, yaw)."""
    p, q = pose.position, pose.orientation
    return Pose2D.from_quaternion(float(p.x), float(p.y), float(q.x), float(q.y), float(q.z), float(q.w))


def odometry_to_pose2d(msg: Any) -> Pose2D:
    """``nav_msgs/Odometry`` -> the planar pose of its child frame in its header frame."""
    return pose_to_pose2d(msg.pose.pose)


def pose_stamped_to_pose2d(msg: Any) -> Pose2D:
    """``geometry_msgs/PoseStamped`` -> planar pose in its header frame."""
    return pose_to_pose2d(msg.pose)


def _pose_msg(make: MessageFactory, pose: Pose2D, z: float = 0.0) -> Any:
    return make(
        "geometry_msgs/msg/Pose",
        position=make("geometry_msgs/msg/Point", x=float(pose.x), y=float(pose.y), z=float(z)),
        orientation=_quaternion_msg(make, pose.quaternion()),
    )


def pose2d_to_pose_stamped(make: MessageFactory, pose: Pose2D, frame_id: str, t: float, z: float = 0.0) -> Any:
    """A planar pose as a ``geometry_msgs/PoseStamped`` (the plain goal topic's message)."""
    return make("geometry_msgs/msg/PoseStamped", header=header_msg(make, t, frame_id), pose=_pose_msg(make, pose, z))


def odometry_msg(make: MessageFactory, pose: Pose2D, t: float, frame_id: str, child_frame_id: str) -> Any:
    """``nav_msgs/Odometry`` of a planar pose (zero twist, unknown covariance left zero)."""
    return make(
        "nav_msgs/msg/Odometry",
        header=header_msg(make, t, frame_id),
        child_frame_id=child_frame_id,
        pose=make("geometry_msgs/msg/PoseWithCovariance", pose=_pose_msg(make, pose)),
    )


def rgbd_frame(colour: Any, depth: Any, info: Any, T_map_camera: np.ndarray) -> RGBDFrame:
    """One :class:`RGBDFrame` from a synced colour Image, aligned depth Image and CameraInfo."""
    rgb = image_to_rgb(colour)
    depth_m = image_to_depth(depth)
    if rgb.shape[:2] != depth_m.shape:
        raise VinumError(
            f"colour is {rgb.shape[1]}x{rgb.shape[0]} but depth is {depth_m.shape[1]}x{depth_m.shape[0]}",
            hint="subscribe to the depth image aligned to colour (D435: aligned_depth_to_color; ZED: depth_registered)",
        )
    K, d = camera_info_to_intrinsics(info)
    return RGBDFrame(
        stamp=stamp_to_seconds(colour.header.stamp),
        rgb=rgb,
        depth=depth_m,
        K=K,
        T_map_camera=np.asarray(T_map_camera, dtype=float),
        distortion=d,
        frame_id=str(colour.header.frame_id),
    )


# ---------------------------------------------------------------- actions

# action_msgs/GoalStatus codes (ROS 2 actions)
_GOAL_STATUS = {
    0: TaskStatus.PENDING,  # STATUS_UNKNOWN
    1: TaskStatus.PENDING,  # STATUS_ACCEPTED
    2: TaskStatus.ACTIVE,  # STATUS_EXECUTING
    3: TaskStatus.ACTIVE,  # STATUS_CANCELING: still running until the server confirms
    4: TaskStatus.SUCCEEDED,  # STATUS_SUCCEEDED
    5: TaskStatus.CANCELLED,  # STATUS_CANCELED
    6: TaskStatus.FAILED,  # STATUS_ABORTED
}


def goal_status_to_task(status: int) -> TaskStatus:
    """An ``action_msgs/GoalStatus`` code as a :class:`TaskStatus`."""
    return _GOAL_STATUS.get(int(status), TaskStatus.FAILED)


def navigate_goal(make: MessageFactory, pose: Pose2D, frame_id: str, t: float, behavior_tree: str = "") -> Any:
    """A ``NavigateToPose`` goal for a planar base pose (``behavior_tree`` '' = Nav2's default)."""
    return make(f"{_NAV}_Goal", pose=pose2d_to_pose_stamped(make, pose, frame_id, t), behavior_tree=behavior_tree)


def navigate_feedback_msg(
    make: MessageFactory,
    current: Pose2D,
    frame_id: str,
    t: float,
    distance_remaining: float,
    elapsed: float = 0.0,
    eta: float = 0.0,
    recoveries: int = 0,
) -> Any:
    """A ``NavigateToPose`` feedback (what Nav2 sends; the sim->bag writer and mock servers use it)."""
    return make(
        f"{_NAV}_Feedback",
        current_pose=pose2d_to_pose_stamped(make, current, frame_id, t),
        navigation_time=time_msg(make, elapsed, "builtin_interfaces/msg/Duration"),
        estimated_time_remaining=time_msg(make, eta, "builtin_interfaces/msg/Duration"),
        number_of_recoveries=int(recoveries),
        distance_remaining=float(distance_remaining),
    )


def navigate_feedback(msg: Any) -> dict[str, Any]:
    """``NavigateToPose`` feedback as the Task feedback dict the leaves read."""
    return {
        "distance_remaining": float(msg.distance_remaining),
        "navigation_time": duration_to_seconds(msg.navigation_time),
        "eta": duration_to_seconds(msg.estimated_time_remaining),
        "recoveries": int(msg.number_of_recoveries),
        "pose": pose_stamped_to_pose2d(msg.current_pose),
    }


def navigate_result_msg(make: MessageFactory, error_code: int = 0, error_msg: str = "") -> Any:
    """A ``NavigateToPose`` result (0 = NONE; on an abort Jazzy's Nav2 sends the failing BT node's code, e.g. FollowPath 105)."""
    return make(f"{_NAV}_Result", error_code=int(error_code), error_msg=error_msg)


def navigate_result(msg: Any, status: int) -> tuple[TaskStatus, dict[str, Any]]:
    """A ``NavigateToPose`` result and its goal status as (TaskStatus, ``{"code", "message"}``)."""
    task = goal_status_to_task(status)
    message = str(msg.error_msg) or {TaskStatus.SUCCEEDED: "arrived", TaskStatus.CANCELLED: "cancelled"}.get(task, f"navigation ended with goal status {int(status)}")
    return task, {"code": int(msg.error_code), "message": message}


def prune_goal(make: MessageFactory, vine: PruneRequest, frame_id: str, t: float) -> Any:
    """A ``PruneVine`` goal for ``vine`` (the trunk pose has identity orientation)."""
    pose = make(
        "geometry_msgs/msg/Pose",
        position=make("geometry_msgs/msg/Point", x=float(vine.x), y=float(vine.y), z=float(vine.z)),
        orientation=_quaternion_msg(make, (0.0, 0.0, 0.0, 1.0)),
    )
    trunk = make("geometry_msgs/msg/PoseStamped", header=header_msg(make, t, frame_id), pose=pose)
    return make(f"{_PRUNE}_Goal", vine_id=int(vine.vine_id), trunk_pose=trunk)


def prune_goal_request(goal: Any) -> PruneRequest:
    """A ``PruneVine`` goal read back as a :class:`PruneRequest` (what an arm server sees)."""
    p = goal.trunk_pose.pose.position
    return PruneRequest(int(goal.vine_id), float(p.x), float(p.y), float(p.z))


def prune_feedback_msg(make: MessageFactory, phase: str, cuts_done: int = 0) -> Any:
    """A ``PruneVine`` feedback."""
    return make(f"{_PRUNE}_Feedback", phase=phase, cuts_done=int(cuts_done))


def prune_feedback(msg: Any) -> dict[str, Any]:
    """``PruneVine`` feedback as the Task feedback dict."""
    return {"phase": str(msg.phase), "cuts_done": int(msg.cuts_done)}


def prune_result_msg(make: MessageFactory, success: bool, error_code: int = 0, message: str = "") -> Any:
    """A ``PruneVine`` result."""
    return make(f"{_PRUNE}_Result", success=bool(success), error_code=int(error_code), message=message)


def prune_result(msg: Any, status: int) -> tuple[TaskStatus, dict[str, Any]]:
    """A ``PruneVine`` result and goal status as (TaskStatus, ``{"code", "message"}``).

    A server that reports SUCCEEDED but ``success: false`` has not pruned: FAILED.
    """
    task = goal_status_to_task(status)
    if task is TaskStatus.SUCCEEDED and not bool(msg.success):
        task = TaskStatus.FAILED
    return task, {"code": int(msg.error_code), "message": str(msg.message) or task.value}


# ---------------------------------------------------------------- markers

_GREEN, _GREY, _BLUE, _ORANGE, _RED = (0.1, 0.8, 0.2), (0.6, 0.6, 0.6), (0.2, 0.4, 1.0), (1.0, 0.6, 0.1), (0.9, 0.1, 0.1)


def _colour(make: MessageFactory, rgb: Sequence[float], a: float = 1.0) -> Any:
    return make("std_msgs/msg/ColorRGBA", r=float(rgb[0]), g=float(rgb[1]), b=float(rgb[2]), a=float(a))


def _marker(make: MessageFactory, t: float, frame_id: str, ns: str, mid: int, mtype: str, **fields: Any) -> Any:
    kinds = {"ARROW": 0, "CUBE": 1, "SPHERE": 2, "CYLINDER": 3, "LINE_STRIP": 4, "SPHERE_LIST": 7, "TEXT": 9}
    return make(_MARKER, header=header_msg(make, t, frame_id), ns=ns, id=int(mid), type=kinds[mtype], action=0, **fields)


def _vec(make: MessageFactory, x: float, y: float, z: float) -> Any:
    return make("geometry_msgs/msg/Vector3", x=float(x), y=float(y), z=float(z))


def _point(make: MessageFactory, x: float, y: float, z: float = 0.0) -> Any:
    return make("geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z))


def track_markers(make: MessageFactory, tracks: Iterable[VineTrack], frame_id: str, t: float) -> list[Any]:
    """Vine tracks as cylinders (green confirmed, grey tentative) plus labels, marker ids 0, 1, ...

    Each cylinder sits at the track's (x, y) with radius its spread (at least 5 cm);
    the ``text`` of its label is ``"vine <id> (<hits>)"`` for a confirmed vine (its
    vine number) and ``"? (<hits>)"`` for a tentative track (no number yet).
    """
    markers = []
    for number, track in enumerate(tracks):
        colour = _GREEN if track.confirmed else _GREY
        diameter = max(0.1, 2.0 * float(track.spread))
        markers.append(
            _marker(
                make,
                t,
                frame_id,
                "vine_tracks",
                number,
                "CYLINDER",
                pose=_pose_msg(make, Pose2D(track.x, track.y), 0.5),
                scale=_vec(make, diameter, diameter, 1.0),
                color=_colour(make, colour, 0.8),
            )
        )
        markers.append(
            _marker(
                make,
                t,
                frame_id,
                "vine_labels",
                number,
                "TEXT",
                pose=_pose_msg(make, Pose2D(track.x, track.y), 1.2),
                scale=_vec(make, 0.0, 0.0, 0.2),
                color=_colour(make, (1.0, 1.0, 1.0)),
                text=f"vine {track.id} ({track.hits})" if track.id else f"? ({track.hits})",
            )
        )
    return markers


def detection_markers(make: MessageFactory, detections: Iterable[TrunkDetection], frame_id: str, t: float) -> list[Any]:
    """One frame's trunk detections as a single orange SPHERE_LIST (empty list: no marker)."""
    points = [_point(make, d.x, d.y, d.z) for d in detections]
    if not points:
        return []
    return [
        _marker(
            make,
            t,
            frame_id,
            "detections",
            0,
            "SPHERE_LIST",
            pose=_pose_msg(make, Pose2D(0.0, 0.0)),
            scale=_vec(make, 0.08, 0.08, 0.08),
            color=_colour(make, _ORANGE),
            points=points,
        )
    ]


def row_markers(make: MessageFactory, row: RowLine, frame_id: str, t: float, half_length: float = 20.0, marker_id: int = 0) -> list[Any]:
    """The fitted row as a blue LINE_STRIP through ``row.point`` along ``row.direction``."""
    (px, py), (dx, dy) = row.point, row.direction
    ends = [_point(make, px - half_length * dx, py - half_length * dy), _point(make, px + half_length * dx, py + half_length * dy)]
    return [
        _marker(
            make, t, frame_id, "row", marker_id, "LINE_STRIP", pose=_pose_msg(make, Pose2D(0.0, 0.0)), scale=_vec(make, 0.05, 0.0, 0.0), color=_colour(make, _BLUE), points=ends
        )
    ]


def pose_markers(make: MessageFactory, poses: Sequence[Pose2D], frame_id: str, t: float, ns: str) -> list[Any]:
    """Base poses as arrows (``ns`` ``goals``: red, anything else, e.g. ``achieved``: green); id = index."""
    colour = _RED if ns == "goals" else _GREEN
    return [
        _marker(make, t, frame_id, ns, i, "ARROW", pose=_pose_msg(make, pose, 0.05), scale=_vec(make, 0.5, 0.08, 0.08), color=_colour(make, colour)) for i, pose in enumerate(poses)
    ]


def marker_array(make: MessageFactory, markers: Sequence[Any], t: float = 0.0, frame_id: str = "map", clear: bool = False) -> Any:
    """A ``visualization_msgs/MarkerArray``; ``clear`` first deletes every earlier marker (DELETEALL)."""
    items = list(markers)
    if clear:
        items.insert(0, make(_MARKER, header=header_msg(make, t, frame_id), action=3))
    return make("visualization_msgs/msg/MarkerArray", markers=items)


# ---------------------------------------------------------------- tree status


def tree_snapshot(tree: TreeEvent | None, tick: TickEvent) -> dict[str, Any]:
    """The tree's status after one tick, as the JSON published on the tree-status topic.

    ``{"tree", "seq", "t", "status", "nodes": [{"id", "name", "path", "type", "parent",
    "status", "feedback"}], "mission": {...}}``; node facts come from the run's ``tree``
    event (absent fields are empty when it is unknown).
    """
    infos = {n.id: n for n in tree.nodes} if tree is not None else {}
    nodes = []
    for status in tick.nodes:
        info = infos.get(status.id)
        nodes.append(
            {
                "id": status.id,
                "name": info.name if info else "",
                "path": info.path if info else "",
                "type": info.type if info else "",
                "parent": info.parent if info else None,
                "status": status.status,
                "feedback": status.feedback,
            }
        )
    return {
        "tree": tree.tree_name if tree is not None else "",
        "seq": tick.seq,
        "t": tick.t,
        "status": tick.status,
        "nodes": nodes,
        "mission": jsonable(tick.mission),
    }


def string_msg(make: MessageFactory, value: dict[str, Any] | str) -> Any:
    """A ``std_msgs/String`` holding ``value`` (a dict is written as compact JSON)."""
    text = value if isinstance(value, str) else json.dumps(value, separators=(",", ":"), allow_nan=False)
    return make("std_msgs/msg/String", data=text)
