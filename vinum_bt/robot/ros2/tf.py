"""A small, pure tf buffer: chains of timed transforms looked up as one 4x4 matrix.

ROS publishes the robot's frames as a tree of transforms on ``/tf`` (timed:
``map -> odom`` from localisation, ``odom -> base_link`` from odometry) and
``/tf_static`` (fixed: ``base_link -> camera_link -> camera_color_optical_frame``).
To place a camera frame in the map the adapter needs ``T_map_camera`` *at the image
stamp*: every edge of the chain evaluated at that time, then multiplied.

:class:`TransformTree` does exactly that with numpy alone, so the live adapter and
bag replay share one implementation (and it is testable without tf2):

* :meth:`TransformTree.add` stores ``T_parent_child`` at a stamp (or as static);
* :meth:`TransformTree.lookup` finds the path between two frames through the tree
  and composes the edges, interpolating each timed edge between its two nearest
  samples (linear in translation, slerp in rotation). Asking outside an edge's
  recorded time span by more than ``tolerance`` seconds is a :class:`LookupError`,
  as tf2's extrapolation error is.

Matrices follow the convention ``p_parent = T_parent_child @ p_child``.
"""

from __future__ import annotations

import bisect
from collections import deque

import numpy as np

__all__ = ["TransformTree", "quaternion_to_matrix", "matrix_to_quaternion", "make_transform"]


def quaternion_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """The 3x3 rotation of a quaternion (normalised first; a zero quaternion is an error)."""
    q = np.array([x, y, z, w], dtype=float)
    norm = np.linalg.norm(q)
    if norm < 1e-12:
        raise ValueError("zero-length quaternion")
    x, y, z, w = q / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(R: np.ndarray) -> tuple[float, float, float, float]:
    """The unit quaternion ``(x, y, z, w)`` of a 3x3 rotation, with ``w >= 0``."""
    m = np.asarray(R, dtype=float)[:3, :3]
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    qa = np.array(q) / np.linalg.norm(q)
    if qa[3] < 0:
        qa = -qa
    return (float(qa[0]), float(qa[1]), float(qa[2]), float(qa[3]))


def make_transform(translation: np.ndarray, quaternion: tuple[float, float, float, float]) -> np.ndarray:
    """A 4x4 homogeneous transform from a translation and a quaternion ``(x, y, z, w)``."""
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(*quaternion)
    T[:3, 3] = np.asarray(translation, dtype=float)[:3]
    return T


def _slerp(q0: np.ndarray, q1: np.ndarray, a: float) -> np.ndarray:
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + a * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = np.arccos(dot)
    return (np.sin((1 - a) * theta) * q0 + np.sin(a * theta) * q1) / np.sin(theta)


class _Edge:
    """The history of one parent->child transform: (stamp, translation, quaternion) samples."""

    def __init__(self, parent: str, static: bool, cache_time: float) -> None:
        self.parent = parent
        self.static = static
        self.cache_time = cache_time
        self.stamps: deque[float] = deque()
        self.samples: deque[tuple[np.ndarray, np.ndarray]] = deque()

    def add(self, stamp: float, T: np.ndarray) -> None:
        sample = (np.array(T[:3, 3], dtype=float), np.array(matrix_to_quaternion(T[:3, :3])))
        if self.static:
            self.stamps, self.samples = deque([stamp]), deque([sample])
            return
        if self.stamps and stamp < self.stamps[-1]:
            i = bisect.bisect_left(list(self.stamps), stamp)
            self.stamps.insert(i, stamp)
            self.samples.insert(i, sample)
        else:
            self.stamps.append(stamp)
            self.samples.append(sample)
        while self.stamps and self.stamps[-1] - self.stamps[0] > self.cache_time:
            self.stamps.popleft()
            self.samples.popleft()

    def at(self, stamp: float | None, tolerance: float) -> np.ndarray:
        if self.static or stamp is None or len(self.stamps) == 1:
            t, q = self.samples[-1]
            if not self.static and stamp is not None and abs(stamp - self.stamps[-1]) > tolerance:
                raise LookupError(f"no transform at t={stamp:.3f} (only at {self.stamps[-1]:.3f})")
            return make_transform(t, tuple(q))
        stamps = list(self.stamps)
        if stamp < stamps[0] - tolerance or stamp > stamps[-1] + tolerance:
            raise LookupError(f"t={stamp:.3f} is outside the recorded span [{stamps[0]:.3f}, {stamps[-1]:.3f}]")
        i = bisect.bisect_left(stamps, stamp)
        if i <= 0:
            t, q = self.samples[0]
        elif i >= len(stamps):
            t, q = self.samples[-1]
        else:
            t0, t1 = stamps[i - 1], stamps[i]
            a = 0.0 if t1 == t0 else (stamp - t0) / (t1 - t0)
            (p0, q0), (p1, q1) = self.samples[i - 1], self.samples[i]
            t, q = p0 + a * (p1 - p0), _slerp(q0, q1, a)
        return make_transform(t, tuple(q))


class TransformTree:
    """Timed parent->child transforms, looked up along the frame tree at a stamp.

    ``cache_time`` bounds each timed edge's history (seconds, like tf2's buffer);
    ``tolerance`` is how far past the newest (or before the oldest) sample a lookup may
    reach and still use that sample. Each child has one parent, as in tf2.
    """

    def __init__(self, cache_time: float = 10.0, tolerance: float = 0.1) -> None:
        self.cache_time = cache_time
        self.tolerance = tolerance
        self._edges: dict[str, _Edge] = {}  # child -> edge to its parent

    def add(self, parent: str, child: str, T_parent_child: np.ndarray, stamp: float, static: bool = False) -> None:
        """Record ``T_parent_child`` at ``stamp`` (``static`` edges hold for all time)."""
        edge = self._edges.get(child)
        if edge is None or edge.parent != parent or edge.static != static:
            edge = self._edges[child] = _Edge(parent, static, self.cache_time)
        edge.add(stamp, np.asarray(T_parent_child, dtype=float))

    def frames(self) -> set[str]:
        """Every frame named so far."""
        return set(self._edges) | {e.parent for e in self._edges.values()}

    def _chain_to_root(self, frame: str) -> list[str]:
        chain = [frame]
        while chain[-1] in self._edges:
            chain.append(self._edges[chain[-1]].parent)
            if len(chain) > len(self._edges) + 1:
                raise LookupError(f"the tf tree has a loop through {frame!r}")
        return chain

    def lookup(self, target: str, source: str, stamp: float | None = None) -> np.ndarray:
        """``T_target_source`` at ``stamp`` (None: the newest of each edge)."""
        if target == source:
            return np.eye(4)
        up_source = self._chain_to_root(source)
        up_target = self._chain_to_root(target)
        common = next((f for f in up_source if f in up_target), None)
        if common is None:
            known = ", ".join(sorted(self.frames())) or "none"
            raise LookupError(f"no tf path from {source!r} to {target!r} (frames known: {known})")
        T_common_source = np.eye(4)
        for child in up_source[: up_source.index(common)]:
            T_common_source = self._edges[child].at(stamp, self.tolerance) @ T_common_source
        T_common_target = np.eye(4)
        for child in up_target[: up_target.index(common)]:
            T_common_target = self._edges[child].at(stamp, self.tolerance) @ T_common_target
        return np.linalg.inv(T_common_target) @ T_common_source
