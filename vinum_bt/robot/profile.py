"""Robot profiles: the per-robot numbers the mission and the adapters need.

A profile is ``config/robots/<name>.yaml``. The mission reads the approach geometry
(the parallel offset ``d`` and the arm mount), the adapters read the rest: the
simulator its body, camera, motion limits, error model and pruning cycle; the ROS 2
adapter and bag replay only its name, which picks ``config/ros2/<name>.yaml`` (topics,
frames, QoS: :mod:`vinum_bt.robot.ros2.config`). Values are validated on load
and every problem is reported as ``path:line:col``, all problems of a file at once.

Values are read with :class:`vinum_bt.validate.SectionReader`, the reader every
config file uses: finite numbers within the limits of ``docs/inputs.md`` (a camera of
at most 4096 x 4096 pixels, speeds a legged robot reaches, ...), unknown keys refused.
"""

from __future__ import annotations

import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path

from vinum_bt.errors import Diagnostic, Position, VinumError
from vinum_bt.resources import config_path
from vinum_bt.types import ARM_SIDES, RowSide
from vinum_bt.validate import SectionReader
from vinum_bt.yamlpos import PosDict, load_yaml

__all__ = [
    "RobotProfile",
    "BodySpec",
    "CameraSpec",
    "MotionSpec",
    "ErrorSpec",
    "PruningSpec",
    "load_profile",
]

MAX_PIXELS = 4096
"""The largest camera side (pixels) a profile may give: more than any RGB-D camera a robot carries."""


@dataclass(frozen=True)
class BodySpec:
    """The robot's body in the simulator.

    ``kind`` is ``box`` (a proxy box ``size`` = length, width, height) or ``urdf``
    (``urdf`` resolved against pybullet_data). ``base_height`` is the height of
    ``base_link`` above the ground when standing.
    """

    kind: str = "box"
    size: tuple[float, float, float] = (0.6, 0.3, 0.3)
    mass: float = 20.0
    base_height: float = 0.4
    urdf: str = ""
    colour: tuple[float, float, float] = (0.2, 0.2, 0.22)


@dataclass(frozen=True)
class CameraSpec:
    """A pinhole RGB-D camera, its mount on the base and its depth faults.

    ``mount_xyz`` is the camera position in ``base_link`` (x forward, y left, z up) and
    ``mount_rpy`` its roll/pitch/yaw there, where zero means looking along the base's
    +x; pitch > 0 tilts it down. Depth outside ``depth_range`` is NaN. The depth noise
    is Gaussian with standard deviation ``noise_at_1m * z**2`` (stereo depth error
    grows with distance squared); ``dropout`` is the fraction of pixels with no depth
    even in clear air (stereo matching failures).
    """

    model: str = "generic"
    width: int = 640
    height: int = 480
    fx: float = 615.0
    fy: float = 615.0
    cx: float = 320.0
    cy: float = 240.0
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    mount_xyz: tuple[float, float, float] = (0.3, 0.0, 0.1)
    mount_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    depth_min: float = 0.2
    depth_max: float = 10.0
    noise_at_1m: float = 0.002
    dropout: float = 0.0
    fps: float = 15.0


@dataclass(frozen=True)
class MotionSpec:
    """The base's goal follower: speed and turn limits and when a goal counts as reached.

    ``goal_tolerance`` (metres) and ``yaw_tolerance`` (radians) are the controller's
    stopping band: it stops as soon as its own estimate is that close to the goal.
    """

    max_speed: float = 0.4
    max_lateral_speed: float = 0.2
    max_turn_rate: float = 0.6
    goal_tolerance: float = 0.03
    yaw_tolerance: float = 0.05
    gain: float = 1.5


@dataclass(frozen=True)
class ErrorSpec:
    """Where the base's errors arise (see docs/simulator.md, "Error model").

    Odometry: each run draws a scale bias ``~N(0, scale_sigma)`` and a heading bias
    ``~N(0, heading_bias_per_metre)`` rad per metre walked; on top, the true pose
    takes a random walk of ``drift_per_metre`` metres and ``heading_noise_per_metre``
    radians per square-root metre walked. Turning on the spot slips too:
    ``turn_slip_per_radian`` metres and ``turn_heading_noise_per_radian`` radians per
    square-root radian turned. The robot's own estimate follows the commanded motion
    exactly, so it drifts away from the truth as it walks and turns.
    """

    scale_sigma: float = 0.0
    heading_bias_per_metre: float = 0.0
    drift_per_metre: float = 0.0
    heading_noise_per_metre: float = 0.0
    turn_slip_per_radian: float = 0.0
    turn_heading_noise_per_radian: float = 0.0


@dataclass(frozen=True)
class PruningSpec:
    """The arm's cycle: how long it takes (seconds) and how often it fails."""

    duration: float = 5.0
    failure_probability: float = 0.0


@dataclass(frozen=True)
class RobotProfile:
    """A robot profile.

    ``approach_offset`` is the paper's *d*: the lateral distance from the trunk to the
    point beside it where the arm base should be. ``arm_mount`` is the arm base in the
    base frame (x forward, y left, metres). ``arm_side`` is the side of the body the
    arm works on (``left`` or ``right``): the vine must be on that side. ``body``,
    ``camera``, ``motion``, ``errors`` and ``pruning`` are what the simulator uses.
    """

    name: str
    approach_offset: float
    arm_mount: tuple[float, float]
    arm_side: RowSide = RowSide.LEFT
    source: str = ""
    body: BodySpec = field(default_factory=BodySpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    motion: MotionSpec = field(default_factory=MotionSpec)
    errors: ErrorSpec = field(default_factory=ErrorSpec)
    pruning: PruningSpec = field(default_factory=PruningSpec)

    @property
    def alley_width(self) -> float:
        """The narrowest alley (metres, row line to row line) the robot can work a row from: *d* plus half its body's width.

        Standing at *d* from one row, its far side is this far from that row's line; two
        lines of trunks closer together than this are not two rows, so one is clutter
        (the row fit uses it).
        """
        return self.approach_offset + 0.5 * self.body.size[1]


def _urdf_exists(name: str) -> bool:
    """True when the simulator will find ``name``: under pybullet_data, or as a path."""
    spec = importlib.util.find_spec("pybullet_data")
    folders = list(spec.submodule_search_locations or []) if spec is not None else []
    return Path(name).is_file() or any((Path(folder) / name).is_file() for folder in folders)


def _read_body(r: SectionReader) -> BodySpec:
    d = BodySpec()
    kind = r.choice("kind", ("box", "urdf"), d.kind)
    spec = BodySpec(
        kind=kind,
        size=r.vector("size", 3, d.size, low=0.01, high=5.0),  # type: ignore[arg-type]
        mass=r.number("mass", d.mass, positive=True, high=2000.0),
        base_height=r.number("base_height", d.base_height, positive=True, high=3.0),
        urdf=r.text("urdf", ""),
        colour=r.vector("colour", 3, d.colour, low=0.0, high=1.0),  # type: ignore[arg-type]
    )
    if kind == "urdf" and not spec.urdf:
        r.problems.append(Diagnostic(r.data.pos, "body.kind is 'urdf' but body.urdf is missing", "add urdf: aliengo/aliengo.urdf"))
    elif kind == "urdf" and not _urdf_exists(spec.urdf):
        r.bad("urdf", f"names {spec.urdf!r}, which is neither in pybullet_data nor a file", "use a path relative to pybullet_data, e.g. aliengo/aliengo.urdf")
    r.check_unknown()
    return spec


def _read_camera(r: SectionReader) -> CameraSpec:
    d = CameraSpec()
    width, height = r.vector("resolution", 2, (d.width, d.height), low=8, high=MAX_PIXELS, integer=True)
    intr = r.section("intrinsics")
    mount = r.section("mount")
    depth_min, depth_max = r.vector("depth_range", 2, (d.depth_min, d.depth_max), low=0.0, high=100.0)
    if depth_max <= depth_min:
        r.bad("depth_range", f"must be [min, max] with max > min, got {[depth_min, depth_max]}")
    noise = r.section("noise")
    spec = CameraSpec(
        model=r.text("model", d.model),
        width=int(width),
        height=int(height),
        fx=intr.number("fx", d.fx, positive=True, high=1e5),
        fy=intr.number("fy", d.fy, positive=True, high=1e5),
        cx=intr.number("cx", width / 2.0, low=0.0, high=width),
        cy=intr.number("cy", height / 2.0, low=0.0, high=height),
        distortion=r.vector("distortion", 5, d.distortion, low=-100.0, high=100.0),  # type: ignore[arg-type]
        mount_xyz=mount.vector("xyz", 3, d.mount_xyz, low=-5.0, high=5.0),  # type: ignore[arg-type]
        mount_rpy=mount.vector("rpy", 3, d.mount_rpy, low=-math.tau, high=math.tau),  # type: ignore[arg-type]
        depth_min=depth_min,
        depth_max=depth_max,
        noise_at_1m=noise.number("sigma_at_1m", d.noise_at_1m, low=0.0, high=1.0),
        dropout=noise.number("dropout", d.dropout, low=0.0, high=1.0),
        fps=r.number("fps", d.fps, positive=True, high=1000.0),
    )
    for sub in (intr, mount, noise):
        sub.check_unknown()
    r.check_unknown()
    return spec


def _read_motion(r: SectionReader) -> MotionSpec:
    d = MotionSpec()
    spec = MotionSpec(
        max_speed=r.number("max_speed", d.max_speed, positive=True, high=5.0),
        max_lateral_speed=r.number("max_lateral_speed", d.max_lateral_speed, positive=True, high=5.0),
        max_turn_rate=r.number("max_turn_rate", d.max_turn_rate, positive=True, high=10.0),
        goal_tolerance=r.number("goal_tolerance", d.goal_tolerance, positive=True, high=1.0),
        yaw_tolerance=r.number("yaw_tolerance", d.yaw_tolerance, positive=True, high=math.pi),
        gain=r.number("gain", d.gain, positive=True, high=100.0),
    )
    r.check_unknown()
    return spec


def _read_errors(r: SectionReader) -> ErrorSpec:
    d = ErrorSpec()
    spec = ErrorSpec(
        scale_sigma=r.number("scale_sigma", d.scale_sigma, low=0.0, high=0.5),
        heading_bias_per_metre=r.number("heading_bias_per_metre", d.heading_bias_per_metre, low=0.0, high=0.5),
        drift_per_metre=r.number("drift_per_metre", d.drift_per_metre, low=0.0, high=1.0),
        heading_noise_per_metre=r.number("heading_noise_per_metre", d.heading_noise_per_metre, low=0.0, high=0.5),
        turn_slip_per_radian=r.number("turn_slip_per_radian", d.turn_slip_per_radian, low=0.0, high=1.0),
        turn_heading_noise_per_radian=r.number("turn_heading_noise_per_radian", d.turn_heading_noise_per_radian, low=0.0, high=0.5),
    )
    r.check_unknown()
    return spec


def _read_pruning(r: SectionReader) -> PruningSpec:
    d = PruningSpec()
    spec = PruningSpec(
        duration=r.number("duration", d.duration, low=0.0, high=3600.0),
        failure_probability=r.number("failure_probability", d.failure_probability, low=0.0, high=1.0),
    )
    r.check_unknown()
    return spec


def load_profile(name_or_path: str | Path) -> RobotProfile:
    """Load and validate a robot profile by built-in name (``hyqreal``) or path."""
    path = config_path("robots", name_or_path)
    data = load_yaml(path)
    if not isinstance(data, PosDict):
        raise VinumError(f"{path}: a robot profile must be a mapping", where=Position(str(path)), hint="see config/robots/hyqreal.yaml")
    problems: list[Diagnostic] = []
    top = SectionReader(data, "", problems, data.pos)
    name = top.text("name", path.stem)
    top.text("description", "")
    approach = top.section("approach", required=True)
    if problems:  # no approach section: a misspelt one says so, with a did-you-mean
        top.check_unknown(extra=("body", "camera", "motion", "errors", "pruning"))
        raise VinumError(problems)
    d = approach.number("offset_d", positive=True, high=5.0)
    mount = approach.vector("arm_mount", 2, (0.0, 0.0), low=-5.0, high=5.0)
    side = RowSide(approach.choice("arm_side", tuple(s.value for s in ARM_SIDES), RowSide.LEFT.value))
    approach.check_unknown()
    body = _read_body(top.section("body"))
    camera = _read_camera(top.section("camera"))
    motion = _read_motion(top.section("motion"))
    errors = _read_errors(top.section("errors"))
    pruning = _read_pruning(top.section("pruning"))
    top.check_unknown()
    if problems:
        raise VinumError(problems)
    return RobotProfile(
        name=name,
        approach_offset=d,
        arm_mount=(mount[0], mount[1]),
        arm_side=side,
        source=str(path),
        body=body,
        camera=camera,
        motion=motion,
        errors=errors,
        pruning=pruning,
    )
