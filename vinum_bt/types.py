"""The mission's data: the typed values that travel between leaves on the blackboard.

Every layer speaks these types: perception makes
:class:`TrunkDetection`, the clustering filter keeps :class:`VineTrack`, the row fit
gives a :class:`RowLine`, the approach geometry a :class:`Approach`, and the ledger
and reports keep one :class:`VineRecord` per vine. They are defined here once and
imported everywhere else; none of them imports py_trees, rclpy or pybullet.

Frames follow REP-103/105: positions are metres in the ``map`` frame, yaw is radians
counter-clockwise from the map x axis.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

__all__ = [
    "Pose2D",
    "TrunkDetection",
    "VineTrack",
    "RowLine",
    "RowSide",
    "ARM_SIDES",
    "Approach",
    "VineStatus",
    "FINAL",
    "VIEW_COLOURS",
    "VineRecord",
    "wrap_angle",
]


def wrap_angle(angle: float) -> float:
    """Return ``angle`` wrapped to ``(-pi, pi]``."""
    wrapped = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if wrapped == -math.pi else wrapped


@dataclass(frozen=True)
class Pose2D:
    """A planar pose of the base (``base_link`` in ``map``): x, y in metres, yaw in radians."""

    x: float
    y: float
    yaw: float = 0.0

    def quaternion(self) -> tuple[float, float, float, float]:
        """The yaw as a unit quaternion ``(x, y, z, w)`` (rotation about +z)."""
        half = 0.5 * self.yaw
        return (0.0, 0.0, math.sin(half), math.cos(half))

    @staticmethod
    def from_quaternion(x: float, y: float, qx: float, qy: float, qz: float, qw: float) -> Pose2D:
        """Build a planar pose from a position and a quaternion, keeping only the yaw."""
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return Pose2D(x, y, yaw)

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance between the two positions (metres)."""
        return math.hypot(self.x - other.x, self.y - other.y)

    def transform_point(self, lx: float, ly: float) -> tuple[float, float]:
        """Map a point given in this pose's frame (x forward, y left) to the map frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (self.x + c * lx - s * ly, self.y + s * lx + c * ly)


@dataclass(frozen=True)
class TrunkDetection:
    """One trunk seen in one frame, already in the map frame.

    ``source`` names what made it (``"colour"``, ``"maskrcnn"``, ...); ``score`` is the
    detector's confidence in [0, 1]; ``z`` is the height of the chosen trunk point.
    ``range_m`` is the camera-to-point distance, which later stages may use to weigh
    close (more accurate) detections over far ones.
    """

    stamp: float
    x: float
    y: float
    z: float = 0.0
    score: float = 1.0
    source: str = "unknown"
    range_m: float = float("nan")


@dataclass(frozen=True)
class VineTrack:
    """A cluster of detections of one trunk (Algorithm 1).

    ``x, y`` is the rolling average of the merged detections, ``hits`` how many were
    merged (the paper's *a*), ``spread`` the RMS distance of the merged detections from
    the mean (metres), a confidence measure. ``confirmed`` is ``hits > min_hits``.
    """

    id: int
    x: float
    y: float
    hits: int
    spread: float
    confirmed: bool
    first_seen: float = 0.0
    last_seen: float = 0.0


class RowSide(enum.StrEnum):
    """The one row-side type: which side of the robot, walking along the row direction.

    A fitted row line's ``side`` (``centre`` for the line midway between a row's two
    sides), and the robot profile's ``arm_side`` (left or right). A ``StrEnum``, so it
    compares equal to its value (``RowSide.LEFT == "left"``) and serialises to it.
    """

    LEFT = "left"
    RIGHT = "right"
    CENTRE = "centre"


ARM_SIDES = (RowSide.LEFT, RowSide.RIGHT)
"""The sides an arm (and a single row line) can be on."""


@dataclass(frozen=True)
class RowLine:
    """A fitted row line: a point on it, its unit direction, and which side it is.

    ``direction`` points the way the robot walks down the row. ``inlier_ids`` are the
    vine-track ids on the line; ``residual`` the RMS perpendicular distance of the
    inliers (metres). ``method`` is ``"determinant"`` (the paper's eq. 2) or ``"ransac"``.
    """

    point: tuple[float, float]
    direction: tuple[float, float]
    side: RowSide = RowSide.LEFT
    inlier_ids: tuple[int, ...] = ()
    residual: float = 0.0
    method: str = "determinant"

    @property
    def heading(self) -> float:
        """The row direction as a yaw angle (radians)."""
        return math.atan2(self.direction[1], self.direction[0])

    @property
    def normal(self) -> tuple[float, float]:
        """The left-hand unit normal of the direction."""
        return (-self.direction[1], self.direction[0])


@dataclass(frozen=True)
class Approach:
    """Where the base should stand to work on one vine.

    ``goal`` is the base pose; ``arm_base`` is where the arm mount should then be, beside
    the trunk (the point the paper measured HyQReal's error at); ``trunk`` is the trunk
    position the approach was computed from.
    """

    vine_id: int
    goal: Pose2D
    trunk: tuple[float, float]
    arm_base: tuple[float, float]


class VineStatus(str, enum.Enum):
    """The life of one vine in the ledger."""

    PENDING = "pending"
    REACHED = "reached"
    PRUNED = "pruned"
    SKIPPED = "skipped"
    FAILED = "failed"
    MISSING = "suspected_missing"  # no vine found where the row's spacing says one should stand

    @property
    def handled(self) -> bool:
        """True once the mission must never approach this vine again."""
        return self is not VineStatus.PENDING


VIEW_COLOURS = {
    "pending": "#cfd8dc",
    "reached": "#4fc3f7",
    "pruned": "#66bb6a",
    "skipped": "#ffca28",
    "failed": "#ef5350",
    "suspected_missing": "#ab47bc",
    "path": "#4fc3f7",
    "goal": "#ff7043",
    "row": "#9ccc65",
    "detection": "#90a4ae",
}
"""One colour per vine status (and for the path, goals, row line, detections) in every view:
the dashboard (viz/static, checked by tests/test_viz_report.py), the report, score.png."""

FINAL = (VineStatus.PRUNED, VineStatus.SKIPPED, VineStatus.FAILED)
"""The outcomes a vine keeps: never changed by a later mark, never visited again on a resumed row."""


@dataclass
class VineRecord:
    """The ledger's row for one vine: what happened to it and when."""

    id: int
    x: float
    y: float
    status: VineStatus = VineStatus.PENDING
    reason: str = ""
    arrival_error_m: float | None = None  # the paper's measure: the arm base's true distance from where it should be (simulator only)
    heading_error_rad: float | None = None  # the base's true yaw against the row (simulator only)
    goal_error_m: float | None = None  # the robot's own: its estimated base position's distance from the goal at arrival
    attempts: int = 0
    first_seen: float = 0.0
    updated: float = 0.0
    times: dict[str, float] = field(default_factory=dict)
