"""Robot profiles: the per-robot numbers the mission and the adapters need.

A profile is ``config/robots/<name>.yaml``. The mission reads the approach geometry
(the parallel offset ``d`` and the arm mount), the adapters read the rest: the
simulator its body, camera, motion limits, error model and pruning cycle; the ROS 2
adapter the camera model and its topics (from ``raw``). Values are validated on load
and every problem is reported as ``path:line:col``, all problems of a file at once.

:class:`SectionReader` is the small typed reader every config file of the project's
robot side uses (profiles here, scenarios in :mod:`vinum_bt.robot.sim.scenario`): it
reads numbers, vectors and choices out of a positioned mapping, collects a
:class:`~vinum_bt.errors.Diagnostic` for each bad or unknown key, and returns the
default so that reading goes on and the user sees every problem in one go.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.resources import config_path
from vinum_bt.yamlpos import PosDict, load_yaml

__all__ = [
    "RobotProfile",
    "BodySpec",
    "CameraSpec",
    "MotionSpec",
    "ErrorSpec",
    "PruningSpec",
    "SectionReader",
    "load_profile",
]

_REQUIRED = object()


def _empty(pos: Position) -> PosDict:
    data = PosDict()
    data.pos, data.key_pos, data.value_pos = pos, {}, {}
    return data


class SectionReader:
    """Typed access to one positioned YAML mapping, collecting problems instead of raising.

    ``name`` is the dotted section name used in messages (``camera.noise``);
    ``problems`` is shared by all readers of one file. Each getter returns the value,
    or the default when the key is absent or bad (after recording a diagnostic).
    """

    def __init__(self, data: Any, name: str, problems: list[Diagnostic], where: Position) -> None:
        if data is None:
            data = _empty(where)
        elif not isinstance(data, PosDict):
            problems.append(Diagnostic(where, f"'{name}' must be a mapping, got {type(data).__name__}"))
            data = _empty(where)
        self.data: PosDict = data
        self.name = name
        self.problems = problems
        self._used: set[str] = set()

    def _label(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def _fetch(self, key: str, default: Any) -> tuple[bool, Any]:
        self._used.add(key)
        if key in self.data:
            return True, self.data[key]
        if default is _REQUIRED:
            self.problems.append(Diagnostic(self.data.pos, f"missing '{self._label(key)}'", f"add '{key}:' to this section"))
        return False, default

    def bad(self, key: str, message: str, hint: str = "") -> None:
        """Record a problem with the value under ``key``."""
        self.problems.append(Diagnostic(self.data.pos_of(key), f"{self._label(key)} {message}", hint))

    def has(self, key: str) -> bool:
        """True when ``key`` is present."""
        return key in self.data

    def number(self, key: str, default: Any = _REQUIRED, *, low: float | None = None, high: float | None = None, positive: bool = False) -> float:
        """A real number, optionally within ``[low, high]`` or strictly positive."""
        present, value = self._fetch(key, default)
        if not present:
            return 0.0 if value is _REQUIRED else value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.bad(key, f"must be a number, got {value!r}")
            return 0.0 if default is _REQUIRED else default
        value = float(value)
        if positive and value <= 0:
            self.bad(key, f"must be positive, got {value}")
        elif low is not None and value < low:
            self.bad(key, f"must be >= {low}, got {value}")
        elif high is not None and value > high:
            self.bad(key, f"must be <= {high}, got {value}")
        return value

    def integer(self, key: str, default: Any = _REQUIRED, *, low: int = 0) -> int:
        """A whole number ``>= low``."""
        present, value = self._fetch(key, default)
        if not present:
            return 0 if value is _REQUIRED else value
        if isinstance(value, bool) or not isinstance(value, int):
            self.bad(key, f"must be a whole number, got {value!r}")
            return 0 if default is _REQUIRED else default
        if value < low:
            self.bad(key, f"must be >= {low}, got {value}")
        return value

    def vector(self, key: str, length: int, default: Any = _REQUIRED, *, low: float | None = None) -> tuple[float, ...]:
        """A list of ``length`` numbers (each ``>= low`` when given)."""
        present, value = self._fetch(key, default)
        zero = tuple([0.0] * length)
        if not present:
            return zero if value is _REQUIRED else tuple(float(v) for v in value)
        ok = isinstance(value, list) and len(value) == length and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok:
            self.bad(key, f"must be a list of {length} numbers, got {value!r}", f"write e.g. {key}: {list(zero)}")
            return zero if default is _REQUIRED else tuple(float(v) for v in default)
        if low is not None and any(v < low for v in value):
            self.bad(key, f"values must be >= {low}, got {value!r}")
        return tuple(float(v) for v in value)

    def text(self, key: str, default: Any = _REQUIRED) -> str:
        """A string."""
        present, value = self._fetch(key, default)
        if not present:
            return "" if value is _REQUIRED else value
        if not isinstance(value, str):
            self.bad(key, f"must be a string, got {value!r}")
            return "" if default is _REQUIRED else default
        return value

    def choice(self, key: str, options: Iterable[str], default: Any = _REQUIRED) -> str:
        """One of ``options``."""
        options = list(options)
        value = self.text(key, default)
        if key in self.data and isinstance(self.data[key], str) and value not in options:
            self.bad(key, f"must be one of {', '.join(options)}; got {value!r}", closest(value, options))
            return options[0] if default is _REQUIRED else default
        return value

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        """true or false."""
        present, value = self._fetch(key, default)
        if not present:
            return False if value is _REQUIRED else value
        if not isinstance(value, bool):
            self.bad(key, f"must be true or false, got {value!r}")
            return False if default is _REQUIRED else default
        return value

    def section(self, key: str, *, required: bool = False) -> SectionReader:
        """The nested mapping under ``key`` (an empty one when absent and not required)."""
        self._used.add(key)
        if key not in self.data and required:
            self.problems.append(Diagnostic(self.data.pos, f"missing section '{self._label(key)}'", f"add '{key}:' here"))
        return SectionReader(self.data.get(key), self._label(key), self.problems, self.data.pos_of(key))

    def raw(self, key: str, default: Any = None) -> Any:
        """The value under ``key`` unchecked (for lists of mappings the caller walks)."""
        self._used.add(key)
        return self.data.get(key, default)

    def check_unknown(self, extra: Iterable[str] = ()) -> None:
        """Record every key that no getter asked for (typos) with a 'did you mean'."""
        known = self._used | set(extra)
        for key in self.data:
            if key not in known:
                self.problems.append(
                    Diagnostic(self.data.key_pos_of(key), f"unknown key '{self._label(str(key))}'", closest(str(key), known) or f"known keys: {', '.join(sorted(known))}")
                )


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
    radians per square-root metre walked. The robot's own estimate follows the
    commanded motion exactly, so it drifts away from the truth as it walks.
    """

    scale_sigma: float = 0.0
    heading_bias_per_metre: float = 0.0
    drift_per_metre: float = 0.0
    heading_noise_per_metre: float = 0.0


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
    ``camera``, ``motion``, ``errors`` and ``pruning`` are what the simulator uses;
    ``raw`` keeps the whole parsed file for the other adapters.
    """

    name: str
    approach_offset: float
    arm_mount: tuple[float, float]
    arm_side: str = "left"
    raw: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    source: str = ""
    body: BodySpec = field(default_factory=BodySpec)
    camera: CameraSpec = field(default_factory=CameraSpec)
    motion: MotionSpec = field(default_factory=MotionSpec)
    errors: ErrorSpec = field(default_factory=ErrorSpec)
    pruning: PruningSpec = field(default_factory=PruningSpec)


def _read_body(r: SectionReader) -> BodySpec:
    d = BodySpec()
    kind = r.choice("kind", ("box", "urdf"), d.kind)
    spec = BodySpec(
        kind=kind,
        size=r.vector("size", 3, d.size, low=0.01),  # type: ignore[arg-type]
        mass=r.number("mass", d.mass, positive=True),
        base_height=r.number("base_height", d.base_height, positive=True),
        urdf=r.text("urdf", ""),
        colour=r.vector("colour", 3, d.colour, low=0.0),  # type: ignore[arg-type]
    )
    if kind == "urdf" and not spec.urdf:
        r.problems.append(Diagnostic(r.data.pos, "body.kind is 'urdf' but body.urdf is missing", "add urdf: aliengo/aliengo.urdf"))
    r.check_unknown()
    return spec


def _read_camera(r: SectionReader) -> CameraSpec:
    d = CameraSpec()
    width, height = r.vector("resolution", 2, (d.width, d.height), low=8)
    intr = r.section("intrinsics")
    mount = r.section("mount")
    depth_min, depth_max = r.vector("depth_range", 2, (d.depth_min, d.depth_max), low=0.0)
    if depth_max <= depth_min:
        r.bad("depth_range", f"must be [min, max] with max > min, got {[depth_min, depth_max]}")
    noise = r.section("noise")
    spec = CameraSpec(
        model=r.text("model", d.model),
        width=int(width),
        height=int(height),
        fx=intr.number("fx", d.fx, positive=True),
        fy=intr.number("fy", d.fy, positive=True),
        cx=intr.number("cx", width / 2.0),
        cy=intr.number("cy", height / 2.0),
        distortion=r.vector("distortion", 5, d.distortion),  # type: ignore[arg-type]
        mount_xyz=mount.vector("xyz", 3, d.mount_xyz),  # type: ignore[arg-type]
        mount_rpy=mount.vector("rpy", 3, d.mount_rpy),  # type: ignore[arg-type]
        depth_min=depth_min,
        depth_max=depth_max,
        noise_at_1m=noise.number("sigma_at_1m", d.noise_at_1m, low=0.0),
        dropout=noise.number("dropout", d.dropout, low=0.0, high=1.0),
        fps=r.number("fps", d.fps, positive=True),
    )
    for sub in (intr, mount, noise):
        sub.check_unknown()
    r.check_unknown()
    return spec


def _read_motion(r: SectionReader) -> MotionSpec:
    d = MotionSpec()
    spec = MotionSpec(
        max_speed=r.number("max_speed", d.max_speed, positive=True),
        max_lateral_speed=r.number("max_lateral_speed", d.max_lateral_speed, positive=True),
        max_turn_rate=r.number("max_turn_rate", d.max_turn_rate, positive=True),
        goal_tolerance=r.number("goal_tolerance", d.goal_tolerance, positive=True),
        yaw_tolerance=r.number("yaw_tolerance", d.yaw_tolerance, positive=True),
        gain=r.number("gain", d.gain, positive=True),
    )
    r.check_unknown()
    return spec


def _read_errors(r: SectionReader) -> ErrorSpec:
    spec = ErrorSpec(
        scale_sigma=r.number("scale_sigma", 0.0, low=0.0, high=0.5),
        heading_bias_per_metre=r.number("heading_bias_per_metre", 0.0, low=0.0, high=0.5),
        drift_per_metre=r.number("drift_per_metre", 0.0, low=0.0, high=1.0),
        heading_noise_per_metre=r.number("heading_noise_per_metre", 0.0, low=0.0, high=0.5),
    )
    r.check_unknown()
    return spec


def _read_pruning(r: SectionReader) -> PruningSpec:
    spec = PruningSpec(
        duration=r.number("duration", PruningSpec.duration, low=0.0),
        failure_probability=r.number("failure_probability", 0.0, low=0.0, high=1.0),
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
    if problems:
        raise VinumError(problems)
    d = approach.number("offset_d", positive=True)
    mount = approach.vector("arm_mount", 2, (0.0, 0.0))
    side = approach.choice("arm_side", ("left", "right"), "left")
    approach.check_unknown()
    body = _read_body(top.section("body"))
    camera = _read_camera(top.section("camera"))
    motion = _read_motion(top.section("motion"))
    errors = _read_errors(top.section("errors"))
    pruning = _read_pruning(top.section("pruning"))
    top.check_unknown(extra=("ros2",))
    if problems:
        raise VinumError(problems)
    return RobotProfile(
        name=name,
        approach_offset=d,
        arm_mount=(mount[0], mount[1]),
        arm_side=side,
        raw=data,
        source=str(path),
        body=body,
        camera=camera,
        motion=motion,
        errors=errors,
        pruning=pruning,
    )
