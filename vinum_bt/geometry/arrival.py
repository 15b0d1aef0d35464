"""Closed-loop arrival: measure where the arm base truly stands beside the trunk, and correct it.

The paper walks to the approach pose on odometry alone, so every error of the legged
odometry (stride-length bias, heading drift, foot slip) and the locomotion
controller's stopping band ends up in the arm-base error. A camera sees the real
scene, so the *relative* position of a trunk seen now is exact up to depth noise,
whatever the odometry believes. Closing the loop uses that:

1. **Sighting** (before walking, :func:`take_sighting`): from where the robot stands,
   a few frames of the target trunk at close range and of the other trunks and
   stakes in view (the *landmarks*), all in the same, current map frame. The target
   is the detection nearest to the vine's track (the track may be smeared by
   drift); the local row direction is the total-least-squares line through the
   target and the landmarks near the row, or -- robust to trunks that stand off the
   line (jitter) -- :func:`row_tangent`: the tangent at the target of a line or
   parabola fitted through the row's confirmed vines (the whole row seen so far, so a
   curved row's tangent is not its chord).
2. **Relocation** (after arriving, :func:`relocate`): the camera of a quadruped looks
   ahead, so the target beside the arm base is out of view, but the landmarks ahead
   are not. Matching them to the sighting's landmarks gives the rigid motion
   (rotation + translation, :func:`rigid_fit`) between the map frame the robot
   believed then and the one it believes now; applied to the sighted target, it
   gives the target in the current frame, free of the odometry error of the walk.
3. **Residual** (:func:`arm_residual`): the arm base (the profile's arm mount on the
   believed pose) minus where it should be, ``target + d * n`` on the robot's side.
4. **Correction** (:func:`step_goal`): a short goal that moves the base by minus the
   residual, keeping the heading (a quadruped steps sideways). A locomotion
   controller declares a goal reached once it is within its stopping band, so a
   step shorter than the band would never be taken: the goal is placed ``band``
   metres *past* the point wanted, along the motion, and the controller stops where
   it enters its band - at the point wanted.
5. **Staging** (:func:`view_standoff`): with no landmark beyond the target (the end of
   a row) there is nothing to relocate by after the walk, so a target sighted from
   far would be reached on odometry alone, with an error growing with the walk. The
   approach is then split: first to a pose on the approach line, ``s`` metres short
   of the goal, from which the camera still sees the target well inside its field of
   view; the target is sighted again there, and only the short last leg is open loop.
6. **Look** (:func:`turn_goal`): when no landmark is seen after that last leg, the
   base turns on the spot until the camera sees the target itself, measures it (the
   target is then its own landmark), turns back and corrects from that measurement.

Nothing here imports py_trees, rclpy or pybullet.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vinum_bt.geometry.linefit import orient, perpendicular_distances, tls_line
from vinum_bt.geometry.viewing import CameraView
from vinum_bt.types import Pose2D, RowLine, wrap_angle

MATCH_AGREE = 0.1
"""How far apart (m) two landmark pairings' shifts may be and still be the one drift of a walk (a turn of 0.02 rad moves a landmark 3 m ahead by 6 cm)."""

__all__ = [
    "MATCH_AGREE",
    "Sighting",
    "take_sighting",
    "row_tangent",
    "rigid_fit",
    "match_points",
    "fit_matched",
    "relocate",
    "arm_residual",
    "step_goal",
    "turn_goal",
    "Relocation",
    "landmarks_beyond",
    "with_farther_landmarks",
    "view_standoff",
]


@dataclass(frozen=True)
class Sighting:
    """The target trunk and the landmarks seen with it, in one map frame (see the module docstring).

    ``target`` is the trunk (map metres); ``landmarks`` every other object seen in the
    same frames; ``direction`` the local row direction (unit, the way of travel);
    ``seen_from`` where the base stood (None: not known), so the walk from there can be
    compared with the drift measured after it (:mod:`vinum_bt.geometry.stride`).
    """

    vine_id: int
    target: tuple[float, float]
    landmarks: tuple[tuple[float, float], ...]
    direction: tuple[float, float]
    seen_from: tuple[float, float] | None = None


@dataclass(frozen=True)
class Relocation:
    """The sighted target carried into the current frame, and the frame motion that carried it.

    ``rotation`` and ``translation`` map a point of the sighting's frame into the
    current one (``p -> R p + t``): the odometry drift of the walk, which
    :meth:`vinum_bt.geometry.clustering.ClusterFilter.transform` can apply to the map.
    ``matched`` landmarks were paired, with ``rms_m`` left after the fit.
    """

    target: tuple[float, float]
    direction: tuple[float, float]
    matched: int
    rms_m: float
    rotation: tuple[tuple[float, float], tuple[float, float]] = ((1.0, 0.0), (0.0, 1.0))
    translation: tuple[float, float] = (0.0, 0.0)

    def shift_at(self, pose: Pose2D) -> tuple[float, float]:
        """How far the motion moves the point under ``pose``: the drift there, as a pure translation."""
        (a, b), (c, d) = self.rotation
        return (a * pose.x + b * pose.y + self.translation[0] - pose.x, c * pose.x + d * pose.y + self.translation[1] - pose.y)


def take_sighting(
    vine_id: int,
    points: Sequence[tuple[float, float]],
    guess: tuple[float, float],
    row: RowLine,
    associate_radius: float,
    band: float,
    rivals: Sequence[tuple[float, float]] = (),
    seen_from: tuple[float, float] | None = None,
) -> Sighting | None:
    """The :class:`Sighting` of the point nearest ``guess`` (within ``associate_radius``), or None.

    ``points`` are the objects seen from one standpoint (averaged over a few frames).
    ``rivals`` are the other vines' tracks: a point nearer one of them than ``guess``
    is that vine's trunk, not the target (at 0.5 m spacing, 0.35 m of drift would
    otherwise take the neighbour), so then there is no sighting. The row direction is refitted
    through the target and the points within ``band`` of ``row`` when there are at
    least two, else ``row``'s. ``seen_from`` is where the base stands.
    """
    if not points:
        return None
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    gap = np.hypot(pts[:, 0] - guess[0], pts[:, 1] - guess[1])
    k = int(np.argmin(gap))
    if gap[k] > associate_radius:
        return None
    if len(rivals) and float(np.min(np.hypot(*(np.asarray(rivals, dtype=float).reshape(-1, 2) - pts[k]).T))) < gap[k]:
        return None
    direction = np.asarray(row.direction, dtype=float)
    near = perpendicular_distances(pts, pts[k], direction) <= band
    if int(near.sum()) >= 2:
        _, fitted, _ = tls_line(pts[near])
        direction = orient(fitted, direction)
    others = tuple((float(p[0]), float(p[1])) for i, p in enumerate(pts) if i != k)
    return Sighting(vine_id, (float(pts[k, 0]), float(pts[k, 1])), others, (float(direction[0]), float(direction[1])), seen_from)


def row_tangent(
    points: Sequence[tuple[float, float]], at: tuple[float, float], row: RowLine, band: float, window: float, min_points: int = 4, seed: float = 1.5
) -> tuple[float, float] | None:
    """The row direction at ``at``: the tangent at ``at`` of a curve fitted through the row's ``points``.

    The fit starts from the points within ``band`` of the row line through ``at`` (not the
    stakes beside it) and
    ``seed`` metres either side of it along the row (at least the three nearest), and grows
    a metre at a time up to ``window`` metres, each time taking the points within
    ``band`` of the curve fitted so far: a line, or a parabola (in the row's frame) once
    at least 6 points span 3 m, so a curved row's tangent is not its chord's direction.
    The whole row seen so far averages the trunks' lateral jitter. None with fewer than
    ``min_points`` points (the caller keeps its own direction).
    """
    if not points or window <= 0:
        return None
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    here, d0 = np.asarray(at, dtype=float), np.asarray(row.direction, dtype=float)
    d0 = d0 / np.linalg.norm(d0)
    n0 = np.array([-d0[1], d0[0]])
    s, lat = (pts - here) @ d0, (pts - here) @ n0
    reach = min(seed, window)
    near = (np.abs(s) <= window) & (np.abs(lat) <= band)
    chosen = near & (np.abs(s) <= reach)
    if int(chosen.sum()) < 3:  # at least the three nearest along the row: two jittered trunks tilt a line
        nearest = np.flatnonzero(near)[np.argsort(np.abs(s[near]))[:3]]
        chosen = np.zeros(len(pts), dtype=bool)
        chosen[nearest] = True
        reach = max(reach, float(np.abs(s[nearest]).max(initial=0.0)))
    coef = np.zeros(2)
    while True:
        if int(chosen.sum()) < 2:
            return None
        degree = 2 if int(chosen.sum()) >= 6 and float(np.ptp(s[chosen])) >= 3.0 else 1
        coef = np.polyfit(s[chosen], lat[chosen], degree)
        if reach >= window:
            break
        reach = min(window, reach + 1.0)
        chosen = (np.abs(s) <= reach) & (np.abs(lat - np.polyval(coef, s)) <= band)
    if int(chosen.sum()) < min_points:
        return None
    direction = d0 + float(coef[-2]) * n0  # the slope at s = 0
    direction = orient(direction / np.linalg.norm(direction), d0)
    return (float(direction[0]), float(direction[1]))


def rigid_fit(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 2-D rotation ``R`` and translation ``t`` minimising ``sum |R p + t - q|^2`` (Kabsch).

    One pair gives a pure translation; two or more give rotation and translation.
    """
    src, dst = np.asarray(source, float).reshape(-1, 2), np.asarray(target, float).reshape(-1, 2)
    if len(src) != len(dst) or len(src) == 0:
        raise ValueError("rigid_fit needs the same, non-zero number of source and target points")
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    if len(src) == 1:
        return np.eye(2), cd - cs
    h = (src - cs).T @ (dst - cd)
    angle = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])
    return rot, cd - rot @ cs


def match_points(old: Sequence[tuple[float, float]], new: Sequence[tuple[float, float]], match_radius: float, agree: float | None = None) -> list[tuple[int, int]]:
    """Pairs ``(i, j)`` of ``old[i]`` with ``new[j]`` within ``match_radius``: closest pairs first, each point used once.

    With ``agree`` (metres), only the pairs of the one frame shift most of them agree
    on: every pair within ``match_radius`` proposes its shift ``new[j] - old[i]``; a
    pair supports a shift within ``agree`` of its own; the shift the most pairs
    support wins (ties: the smaller), and only its pairs are kept. Closest-first alone
    fails where the scene repeats at twice the drift: with posts half a spacing from
    the vines (0.4 m) and a walk that drifted 0.2 m, a landmark's nearest point is the
    post on the wrong side, and the map would move 0.4 m the wrong way.
    """
    if not len(old) or not len(new):
        return []
    a = np.asarray(old, float).reshape(-1, 2)
    b = np.asarray(new, float).reshape(-1, 2)
    shifts = b[None, :, :] - a[:, None, :]
    dist = np.hypot(shifts[..., 0], shifts[..., 1])
    allowed = dist <= match_radius
    if agree is not None and allowed.any():

        def supporting(pair: tuple[int, int]) -> np.ndarray:
            return allowed & (np.hypot(*(shifts - shifts[pair]).transpose(2, 0, 1)) <= agree)

        def rank(pair: tuple[int, int]) -> tuple[int, float]:
            support = supporting(pair)
            return (min(int(support.any(axis=1).sum()), int(support.any(axis=0).sum())), -float(dist[pair]))

        allowed = supporting(max(((int(i), int(j)) for i, j in zip(*np.nonzero(allowed))), key=rank))
    pairs: list[tuple[int, int]] = []
    used_old: set[int] = set()
    used_new: set[int] = set()
    for flat in np.argsort(np.where(allowed, dist, np.inf), axis=None):
        i, j = divmod(int(flat), dist.shape[1])
        if not allowed[i, j]:
            break
        if i not in used_old and j not in used_new:
            pairs.append((i, j))
            used_old.add(i)
            used_new.add(j)
    return pairs


def fit_matched(
    old: Sequence[tuple[float, float]], new: Sequence[tuple[float, float]], match_radius: float, agree: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Pair ``old`` with ``new`` points (:func:`match_points`, ``agree`` as there) and fit the rigid motion between the pairs.

    Returns ``(src, dst, rotation, shift)``: the paired old and new points, and the
    :func:`rigid_fit` carrying ``src`` onto ``dst``; None when no point pairs up.
    """
    pairs = match_points(old, new, match_radius, agree)
    if not pairs:
        return None
    src = np.asarray(old, float).reshape(-1, 2)[[i for i, _ in pairs]]
    dst = np.asarray(new, float).reshape(-1, 2)[[j for _, j in pairs]]
    rot, shift = rigid_fit(src, dst)
    return src, dst, rot, shift


def relocate(sighting: Sighting, points: Sequence[tuple[float, float]], match_radius: float, agree: float = MATCH_AGREE) -> Relocation | None:
    """Carry the sighted target into the frame of ``points`` (seen now) through the landmarks.

    Each landmark is paired with a point seen now within ``match_radius``, under the
    one shift most pairs agree on within ``agree`` (:func:`match_points`); None when no
    landmark is found.
    """
    fit = fit_matched(sighting.landmarks, points, match_radius, agree)
    if fit is None:
        return None
    src, dst, rot, shift = fit
    rms = float(np.sqrt(np.mean(np.sum((src @ rot.T + shift - dst) ** 2, axis=1))))
    target = rot @ np.asarray(sighting.target, float) + shift
    direction = rot @ np.asarray(sighting.direction, float)
    return Relocation(
        (float(target[0]), float(target[1])),
        (float(direction[0]), float(direction[1])),
        len(src),
        rms,
        ((float(rot[0, 0]), float(rot[0, 1])), (float(rot[1, 0]), float(rot[1, 1]))),
        (float(shift[0]), float(shift[1])),
    )


def arm_residual(arm_base: tuple[float, float], trunk: tuple[float, float], direction: tuple[float, float], offset_d: float) -> tuple[float, float]:
    """Arm base minus its ideal point ``trunk + d * n`` (``n`` the row normal on the arm's side), metres."""
    nx, ny = -direction[1], direction[0]
    if (arm_base[0] - trunk[0]) * nx + (arm_base[1] - trunk[1]) * ny < 0:
        nx, ny = -nx, -ny
    return (arm_base[0] - (trunk[0] + offset_d * nx), arm_base[1] - (trunk[1] + offset_d * ny))


def step_goal(pose: Pose2D, move: tuple[float, float], stop_band: float, yaw: float | None = None) -> Pose2D:
    """A goal that makes a controller with stopping band ``stop_band`` move the base by ``move``.

    The goal lies ``stop_band`` metres past ``pose + move`` along the motion, so the
    controller, which stops on entering its band, stops at ``pose + move``. ``yaw``
    (default: the current heading) is the goal's heading.
    """
    length = math.hypot(move[0], move[1])
    scale = (length + stop_band) / length if length > 1e-9 else 0.0
    return Pose2D(pose.x + move[0] * scale, pose.y + move[1] * scale, pose.yaw if yaw is None else yaw)


def turn_goal(pose: Pose2D, yaw: float, yaw_band: float) -> Pose2D:
    """A goal that makes a controller with yaw band ``yaw_band`` turn the base on the spot to ``yaw``.

    The controller stops turning as soon as its heading is within ``yaw_band`` of the
    goal's, so the goal's heading lies ``yaw_band`` past ``yaw`` along the turn and
    the base stops at ``yaw``, not a band short of it (as :func:`step_goal` does for a
    position). A turn within the band is not taken: the goal is ``yaw`` itself.
    """
    turn = wrap_angle(yaw - pose.yaw)
    aimed = yaw + math.copysign(yaw_band, turn) if abs(turn) > yaw_band else yaw
    return Pose2D(pose.x, pose.y, wrap_angle(aimed))


def landmarks_beyond(sighting: Sighting, margin: float) -> int:
    """How many of the sighting's landmarks lie more than ``margin`` metres past the target along the row."""
    if not sighting.landmarks:
        return 0
    pts = np.asarray(sighting.landmarks, float).reshape(-1, 2) - np.asarray(sighting.target, float)
    return int(np.sum(pts @ np.asarray(sighting.direction, float) > margin))


def with_farther_landmarks(sighting: Sighting, farther: Sequence[tuple[float, float]], goal: Pose2D, camera: CameraView, overshoot: float, band: float) -> Sighting:
    """``sighting`` with the row's trunks among ``farther`` as landmarks too, when none of its own stays in view after the walk.

    At 0.8 m spacing the only landmark is often the next trunk, which a walk that
    overshoots its goal turns out of the camera's view; nothing is then measured and
    the map stops following the drift. A landmark stays in view when ``camera`` sees it
    from ``goal`` and from ``overshoot`` metres past it. The points of ``farther`` (seen
    beyond the sighting's range: noisier depth, better than none) count only within
    ``band`` of the row line through the target: the row's trunks further on, never
    whatever stands past its end.
    """
    past = Pose2D(goal.x + overshoot * math.cos(goal.yaw), goal.y + overshoot * math.sin(goal.yaw), goal.yaw)
    if not farther or any(camera.sees(goal, p) and camera.sees(past, p) for p in sighting.landmarks):
        return sighting
    pts = np.asarray(farther, float).reshape(-1, 2)
    on_row = perpendicular_distances(pts, np.asarray(sighting.target, float), np.asarray(sighting.direction, float)) <= band
    if not on_row.any():
        return sighting
    return dataclasses.replace(sighting, landmarks=sighting.landmarks + tuple((float(x), float(y)) for x, y in pts[on_row]))


def view_standoff(
    goal: Pose2D,
    target: tuple[float, float],
    camera_xy: tuple[float, float],
    camera_yaw: float,
    half_fov: float,
    min_range: float,
    step: float = 0.05,
    farthest: float = 3.0,
) -> float | None:
    """The least distance ``s`` back from ``goal`` (along its heading) from which the camera sees ``target``.

    The camera sits at ``camera_xy`` in the base frame, looking ``camera_yaw`` off the
    base's heading; the target must lie within ``half_fov`` of its axis and at least
    ``min_range`` from it. ``s`` is searched in ``step`` increments up to ``farthest``;
    None when no such pose is found.
    """
    camera = CameraView(camera_xy, camera_yaw, half_fov, min_range)
    c, si = math.cos(goal.yaw), math.sin(goal.yaw)
    for k in range(int(round(farthest / step)) + 1):
        back = k * step
        if camera.sees(Pose2D(goal.x - back * c, goal.y - back * si, goal.yaw), target):
            return back
    return None
