"""Scenario files: what the simulated vineyard contains, read from ``config/scenarios``.

A scenario describes the rows (how many, their spacing, vines per row and their
spacing, position jitter, missing vines, an optional curvature), the trunks and the
cordon wire, the posts, the ground, trunk-like clutter, the lab's red balls (when the
targets are balls, not trunks), the weather (fog, light) and where the robot starts.
:func:`load_scenario` validates every field and reports all problems of a file at
once as ``path:line:col`` (through :class:`vinum_bt.validate.SectionReader`), with the
limits of ``docs/inputs.md`` (a block of at most 50 rows of 500 vines, ...).

Colours are 0-255 RGB triples, exactly as the perception colour segmenter reads them.
Where each object ends up (with jitter and missing vines drawn from the run's seed) is
computed by :mod:`vinum_bt.robot.sim.layout`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError
from vinum_bt.resources import config_path
from vinum_bt.robot.sim.faults import Fault, read_faults
from vinum_bt.types import Pose2D
from vinum_bt.validate import MAX_EXTENT, SectionReader, check_number
from vinum_bt.yamlpos import PosDict, PosList, load_yaml

__all__ = [
    "Colour",
    "RowsSpec",
    "TrunkSpec",
    "BallSpec",
    "PostSpec",
    "WireSpec",
    "ClutterSpec",
    "FogSpec",
    "Scenario",
    "load_scenario",
]

Colour = tuple[int, int, int]

MAX_ROWS = 50
"""Rows in one scenario: a vineyard block the simulator builds in seconds."""
MAX_VINES = 500
"""Vines per row: a 300 m row at 0.6 m spacing."""
MAX_TOTAL_VINES = 5000
"""Vines in the whole scenario (rows x vines)."""
MAX_CLUTTER = 1000
"""Trunk-like clutter objects."""


@dataclass(frozen=True)
class RowsSpec:
    """The row lines.

    Row 0 starts at ``origin`` heading ``heading`` (radians); further rows are stacked
    ``spacing`` metres to its left. ``curvature`` (1/m) bends each row into an arc.
    ``missing`` lists vine indices (in every row) left empty; ``missing_probability``
    drops more at random; ``jitter`` is the standard deviation of trunk positions.
    """

    count: int = 1
    spacing: float = 2.5
    vines: int = 8
    vine_spacing: float = 0.8
    jitter: float = 0.0
    origin: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    curvature: float = 0.0
    missing: tuple[int, ...] = ()
    missing_probability: float = 0.0


@dataclass(frozen=True)
class TrunkSpec:
    """Vine trunks: bark-brown cylinders; each vine's colour varies by up to ``colour_jitter``.

    ``odd_vines`` (indices in every row) are one-off trunks unlike the rest: ``odd_colour``
    and ``odd_diameter`` (default the row's) -- a darker or thinner vine that is hard to see.
    """

    diameter: float = 0.08
    height: float = 1.0
    colour: Colour = (110, 75, 40)
    colour_jitter: int = 8
    odd_vines: tuple[int, ...] = ()
    odd_colour: Colour | None = None
    odd_diameter: float | None = None


@dataclass(frozen=True)
class BallSpec:
    """The lab's red balls (targets ``ball``): radius and centre height above the floor."""

    radius: float = 0.07
    height: float = 0.07
    colour: Colour = (200, 30, 30)


@dataclass(frozen=True)
class PostSpec:
    """Grey row posts: one before the first vine, one after the last, and every ``every`` vines."""

    every: int = 5
    height: float = 1.6
    width: float = 0.08
    colour: Colour = (128, 128, 128)


@dataclass(frozen=True)
class WireSpec:
    """The cordon wire along each row at ``height`` (metres)."""

    enabled: bool = True
    height: float = 0.9
    diameter: float = 0.006
    colour: Colour = (90, 90, 95)


@dataclass(frozen=True)
class ClutterSpec:
    """Trunk-like clutter (wooden stakes) off the row line, which a detector may take for vines.

    ``count`` stakes are placed at random along the rows, ``offset`` = [min, max] metres
    from the row line on either side; ``at`` adds stakes at fixed map positions.
    """

    count: int = 0
    offset: tuple[float, float] = (0.4, 1.2)
    at: tuple[tuple[float, float], ...] = ()
    diameter: float = 0.06
    height: float = 0.8
    colour: Colour = (105, 78, 45)


@dataclass(frozen=True)
class FogSpec:
    """Fog: colour contrast fades as ``1 - exp(-density * z)`` and depth drops out with it.

    A pixel at depth ``z`` loses its depth with probability ``dropout * (1 - exp(-density * z))``.
    """

    density: float = 0.0
    colour: Colour = (200, 200, 205)
    dropout: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """One simulated vineyard (or the lab). ``targets`` is ``trunk`` or ``ball``."""

    name: str
    description: str = ""
    targets: str = "trunk"
    rows: RowsSpec = field(default_factory=RowsSpec)
    trunk: TrunkSpec = field(default_factory=TrunkSpec)
    ball: BallSpec = field(default_factory=BallSpec)
    posts: PostSpec | None = field(default_factory=PostSpec)
    wire: WireSpec = field(default_factory=WireSpec)
    clutter: ClutterSpec = field(default_factory=ClutterSpec)
    fog: FogSpec = field(default_factory=FogSpec)
    light: float = 1.0
    ground_colour: Colour = (96, 104, 72)
    sky_colour: Colour = (178, 200, 222)
    start: Pose2D = Pose2D(-1.5, -1.0, 0.0)
    source: str = ""
    faults: tuple[Fault, ...] = ()  # injected faults (vinum_bt/robot/sim/faults.py)
    georeference: dict[str, float] | None = None  # where the map frame lies on Earth: latitude, longitude, heading_deg (vinum_bt/geometry/georef.py)


def _colour(r: SectionReader, key: str, default: Colour) -> Colour:
    value = r.vector(key, 3, default, low=0.0, high=255.0)
    return (int(value[0]), int(value[1]), int(value[2]))


def _int_list(r: SectionReader, key: str) -> tuple[int, ...]:
    value = r.raw(key, [])
    if not isinstance(value, list) or len(value) > MAX_VINES or any(check_number(v, low=0, high=MAX_VINES, integer=True) for v in value):
        r.bad(key, f"must be a list of vine indices (whole numbers >= 0), got {value!r}", "e.g. missing: [2, 5]")
        return ()
    return tuple(value)


def _points(r: SectionReader, key: str) -> tuple[tuple[float, float], ...]:
    value = r.raw(key, [])
    points = []
    if not isinstance(value, list) or len(value) > MAX_CLUTTER:
        r.bad(key, f"must be a list of at most {MAX_CLUTTER} [x, y] points", f"e.g. {key}: [[1.0, 0.5]]")
        return ()
    for i, item in enumerate(value):
        if isinstance(item, list) and len(item) == 2 and not any(check_number(v, low=-MAX_EXTENT, high=MAX_EXTENT) for v in item):
            points.append((float(item[0]), float(item[1])))
        else:
            where = value.pos_of(i) if isinstance(value, PosList) else r.data.pos_of(key)
            r.problems.append(Diagnostic(where, f"{r.name}.{key}[{i}] must be [x, y] in metres, got {item!r}"))
    return tuple(points)


def _read_rows(r: SectionReader) -> RowsSpec:
    d = RowsSpec()
    spec = RowsSpec(
        count=r.integer("count", d.count, low=1, high=MAX_ROWS),
        spacing=r.number("spacing", d.spacing, low=0.5, high=10.0),
        vines=r.integer("vines", d.vines, low=1, high=MAX_VINES),
        vine_spacing=r.number("vine_spacing", d.vine_spacing, low=0.2, high=5.0),
        jitter=r.number("jitter", d.jitter, low=0.0, high=0.5),
        origin=r.vector("origin", 2, d.origin, low=-MAX_EXTENT, high=MAX_EXTENT),  # type: ignore[arg-type]
        heading=r.number("heading", d.heading, low=-math.tau, high=math.tau),
        curvature=r.number("curvature", d.curvature, low=-0.5, high=0.5),
        missing=_int_list(r, "missing"),
        missing_probability=r.number("missing_probability", d.missing_probability, low=0.0, high=1.0),
    )
    if spec.count * spec.vines > MAX_TOTAL_VINES:
        r.bad("vines", f"gives {spec.count} x {spec.vines} = {spec.count * spec.vines} vines; a scenario holds at most {MAX_TOTAL_VINES}", "simulate fewer rows or shorter rows")
    bad = [i for i in spec.missing if i >= spec.vines]
    if bad:
        r.bad("missing", f"indices {bad} are beyond the row's {spec.vines} vines (0..{spec.vines - 1})")
    r.check_unknown()
    return spec


def _read_trunk(r: SectionReader) -> TrunkSpec:
    d = TrunkSpec()
    spec = TrunkSpec(
        diameter=r.number("diameter", d.diameter, positive=True, high=1.0),
        height=r.number("height", d.height, positive=True, high=5.0),
        colour=_colour(r, "colour", d.colour),
        colour_jitter=r.integer("colour_jitter", d.colour_jitter, low=0, high=255),
        odd_vines=_int_list(r, "odd_vines"),
        odd_colour=_colour(r, "odd_colour", (0, 0, 0)) if r.has("odd_colour") else None,
        odd_diameter=r.number("odd_diameter", 0.0, positive=True, high=1.0) if r.has("odd_diameter") else None,
    )
    r.check_unknown()
    return spec


def _read_ball(r: SectionReader) -> BallSpec:
    d = BallSpec()
    spec = BallSpec(
        radius=r.number("radius", d.radius, positive=True, high=0.5),
        height=r.number("height", d.height, low=0.0, high=5.0),
        colour=_colour(r, "colour", d.colour),
    )
    r.check_unknown()
    return spec


def _read_posts(r: SectionReader) -> PostSpec | None:
    if not r.boolean("enabled", True):
        r.check_unknown(extra=("every", "height", "width", "colour"))
        return None
    d = PostSpec()
    spec = PostSpec(
        every=r.integer("every", d.every, low=1, high=MAX_VINES),
        height=r.number("height", d.height, positive=True, high=5.0),
        width=r.number("width", d.width, positive=True, high=1.0),
        colour=_colour(r, "colour", d.colour),
    )
    r.check_unknown()
    return spec


def _read_wire(r: SectionReader) -> WireSpec:
    d = WireSpec()
    spec = WireSpec(
        enabled=r.boolean("enabled", d.enabled),
        height=r.number("height", d.height, positive=True, high=5.0),
        diameter=r.number("diameter", d.diameter, positive=True, high=0.1),
        colour=_colour(r, "colour", d.colour),
    )
    r.check_unknown()
    return spec


def _read_clutter(r: SectionReader) -> ClutterSpec:
    d = ClutterSpec()
    low, high = r.vector("offset", 2, d.offset, low=0.0, high=20.0)
    if high < low:
        r.bad("offset", f"must be [min, max] with max >= min, got {[low, high]}")
    spec = ClutterSpec(
        count=r.integer("count", d.count, low=0, high=MAX_CLUTTER),
        offset=(low, high),
        at=_points(r, "at"),
        diameter=r.number("diameter", d.diameter, positive=True, high=1.0),
        height=r.number("height", d.height, positive=True, high=5.0),
        colour=_colour(r, "colour", d.colour),
    )
    r.check_unknown()
    return spec


def _read_weather(r: SectionReader) -> tuple[FogSpec, float]:
    fog = r.section("fog")
    d = FogSpec()
    spec = FogSpec(
        density=fog.number("density", d.density, low=0.0, high=10.0),
        colour=_colour(fog, "colour", d.colour),
        dropout=fog.number("dropout", d.dropout, low=0.0, high=1.0),
    )
    fog.check_unknown()
    light = r.number("light", 1.0, low=0.05, high=2.0)
    r.check_unknown()
    return spec, light


def _read_start(r: SectionReader) -> Pose2D:
    x, y, yaw = r.vector("start", 3, (-1.5, -1.0, 0.0), low=-MAX_EXTENT, high=MAX_EXTENT)
    if abs(yaw) > math.tau:
        r.bad("start", f"yaw must be within +-{math.tau:.4f} rad, got {yaw}")
    return Pose2D(x, y, yaw)


def _read_georeference(top: SectionReader) -> dict[str, float] | None:
    if not top.has("georeference"):
        return None
    geo = top.section("georeference")
    georeference = {
        "latitude": geo.number("latitude", low=-90.0, high=90.0),
        "longitude": geo.number("longitude", low=-180.0, high=180.0),
        "heading_deg": geo.number("heading_deg", 90.0, low=-360.0, high=360.0),
    }
    geo.check_unknown()
    return georeference


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load and validate a scenario by built-in name (``default_row``) or path."""
    path = config_path("scenarios", name_or_path)
    data: Any = load_yaml(path)
    if not isinstance(data, PosDict):
        raise VinumError("a scenario file must be a mapping", where=Position(str(path)), hint="see config/scenarios/default_row.yaml")
    problems: list[Diagnostic] = []
    top = SectionReader(data, "", problems, data.pos)
    fog, light = _read_weather(top.section("weather"))
    ground = top.section("ground")
    ground_colour = _colour(ground, "colour", Scenario.ground_colour)
    ground.check_unknown()
    sky = top.section("sky")
    sky_colour = _colour(sky, "colour", Scenario.sky_colour)
    sky.check_unknown()
    scenario = Scenario(
        name=top.text("name", path.stem),
        description=top.text("description", ""),
        targets=top.choice("targets", ("trunk", "ball"), "trunk"),
        rows=_read_rows(top.section("rows", required=True)),
        trunk=_read_trunk(top.section("trunk")),
        ball=_read_ball(top.section("ball")),
        posts=_read_posts(top.section("posts")),
        wire=_read_wire(top.section("wire")),
        clutter=_read_clutter(top.section("clutter")),
        fog=fog,
        light=light,
        ground_colour=ground_colour,
        sky_colour=sky_colour,
        start=_read_start(top),
        source=str(path),
        faults=read_faults(top.raw("faults"), problems, data.pos_of("faults") if "faults" in data else data.pos),
        georeference=_read_georeference(top),
    )
    top.check_unknown()
    if problems:
        raise VinumError(problems)
    return scenario
