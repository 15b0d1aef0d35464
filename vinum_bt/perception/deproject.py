"""Pixels to 3-D points and back: the pinhole camera with plumb-bob distortion.

A pixel ``(u, v)`` with depth ``z`` (metres along the optical axis) is the camera
point ``x = (u' - cx) z / fx``, ``y = (v' - cy) z / fy``, where ``(u', v')`` is the
pixel with lens distortion removed (OpenCV's iterative ``undistortPoints``; a zero
distortion vector skips it). ``K`` is read as ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``
(the paper's pseudo-code unpacks ``cx, cy, fx, fy`` from ``K`` in the wrong order;
this module indexes the matrix). Camera points are in the optical frame (REP-103:
z forward, x right, y down); :func:`camera_to_map` applies the frame's 4x4
``T_map_camera``. :func:`project` is the inverse, used by tests and by the
simulator-facing checks.
"""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["deproject", "project", "camera_to_map", "undistort_pixels"]


def _intrinsics(K: np.ndarray) -> tuple[float, float, float, float]:
    K = np.asarray(K, dtype=np.float64).reshape(3, 3)
    return float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])


def _has_distortion(distortion: np.ndarray | None) -> bool:
    return distortion is not None and bool(np.any(np.asarray(distortion, dtype=np.float64) != 0.0))


def undistort_pixels(pixels: np.ndarray, K: np.ndarray, distortion: np.ndarray | None) -> np.ndarray:
    """``pixels`` (Nx2, u v) with the lens distortion removed, still in pixel units."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    if not _has_distortion(distortion):
        return pixels
    K64 = np.asarray(K, dtype=np.float64).reshape(3, 3)
    undistorted = cv2.undistortPoints(
        pixels.reshape(-1, 1, 2),
        K64,
        np.asarray(distortion, dtype=np.float64),
        P=K64,
        criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12),
    )
    return undistorted.reshape(-1, 2)


def deproject(pixels: np.ndarray, depth: np.ndarray, K: np.ndarray, distortion: np.ndarray | None = None) -> np.ndarray:
    """Camera-frame points (Nx3) of ``pixels`` (Nx2, u v) at depths ``depth`` (N, metres)."""
    fx, fy, cx, cy = _intrinsics(K)
    uv = undistort_pixels(pixels, K, distortion)
    z = np.asarray(depth, dtype=np.float64).reshape(-1)
    return np.stack([(uv[:, 0] - cx) * z / fx, (uv[:, 1] - cy) * z / fy, z], axis=1)


def project(points: np.ndarray, K: np.ndarray, distortion: np.ndarray | None = None) -> np.ndarray:
    """Pixels (Nx2, u v) of camera-frame ``points`` (Nx3, z > 0), distortion applied."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    K64 = np.asarray(K, dtype=np.float64).reshape(3, 3)
    dist = np.asarray(distortion if distortion is not None else np.zeros(5), dtype=np.float64)
    pixels, _ = cv2.projectPoints(points.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K64, dist)
    return pixels.reshape(-1, 2)


def camera_to_map(points: np.ndarray, T_map_camera: np.ndarray) -> np.ndarray:
    """Camera-frame ``points`` (Nx3) expressed in the map frame with the 4x4 camera pose."""
    T = np.asarray(T_map_camera, dtype=np.float64).reshape(4, 4)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return points @ T[:3, :3].T + T[:3, 3]
