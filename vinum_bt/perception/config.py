"""The perception settings file, ``config/perception.yaml``, read and checked.

It names the segmenters (``bark``, ``red_balls``, ``maskrcnn``, and any a user adds)
with their parameters, and how the trunk point is taken from a mask. The file is read
with :class:`vinum_bt.validate.SectionReader`, the reader every config file uses:
each setting is read by the type of its dataclass field, numbers within
:data:`LIMITS`, unknown keys refused with a 'did you mean', every problem reported as
``path:line:col`` with a hint, all problems of a file at once.
:func:`load_perception_config` reads the built-in file or a user's; :func:`override`
then replaces single fields from ``make_detector(**options)`` or the command line,
through the same reader.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, TypeVar

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.perception.colour import ColourConfig, HsvRange
from vinum_bt.perception.trunk_point import METHODS
from vinum_bt.resources import data_dir
from vinum_bt.validate import Range, SectionReader
from vinum_bt.yamlpos import PosDict, PosList, load_yaml

__all__ = [
    "MaskRCNNConfig",
    "TrunkPointConfig",
    "PerceptionConfig",
    "load_perception_config",
    "default_config_path",
    "VARIANTS",
    "NORMALISATIONS",
    "override",
]

VARIANTS = ("mobilenet_v3_lite", "mobilenet_v3", "resnet50_fpn_v2")
"""The Mask R-CNN variants: the CPU-trainable MobileNetV3 one with a slim FPN and heads,
torchvision's MobileNetV3-Large FPN layout, and torchvision's R50-FPN v2."""

NORMALISATIONS = ("imagenet", "per_image")
"""How a Mask R-CNN normalises an image before the network (:mod:`vinum_bt.perception.maskrcnn`)."""


@dataclass(frozen=True)
class MaskRCNNConfig:
    """How a Mask R-CNN segmenter is built and run.

    ``checkpoint`` is a file written by ``vinum detector train`` (empty: the cached
    simulator model of ``vinum detector train --preset sim``); ``threads`` is torch's
    CPU thread count (0: torch's default; 1 is fastest on a loaded machine);
    the checkpoint knows its variant, so ``variant`` (empty: take the checkpoint's) is a
    check that it holds the model a config expects; ``min_size`` / ``max_size`` 0 mean
    the sizes the checkpoint was trained at;
    ``label`` is the class the trunk detector keeps (others, like ``ball``, are dropped
    there but still drawn by ``vinum detector predict``).
    """

    variant: str = ""
    device: str = "auto"
    min_size: int = 0
    max_size: int = 0
    score_threshold: float = 0.5
    mask_threshold: float = 0.5
    detections_per_img: int = 20
    label: str = "trunk"
    checkpoint: str = ""
    threads: int = 0


@dataclass(frozen=True)
class TrunkPointConfig:
    """Which trunk-point method runs, its band fraction, whether to correct to the axis,
    and how close to the left/right image edge a mask may come before it is dropped."""

    method: str = "center"
    band: float = 0.3
    axis_correction: bool = True
    edge_margin_px: int = 1


@dataclass(frozen=True)
class PerceptionConfig:
    """The whole file: trunk-point settings and the segmenters by name."""

    trunk_point: TrunkPointConfig
    segmenters: dict[str, ColourConfig | MaskRCNNConfig] = field(default_factory=dict)
    source: str = ""


def default_config_path() -> Path:
    """The built-in ``config/perception.yaml``."""
    return data_dir() / "config" / "perception.yaml"


LIMITS: dict[str, Range] = {
    "open_px": Range(0, 101, integer=True),
    "close_px": Range(0, 101, integer=True),
    "min_area_px": Range(1, 4096 * 4096, integer=True),
    "adapt_trunks": Range(1, 10_000, integer=True),
    "ground_clearance_m": Range(0.0, 2.0),
    "ground_range_m": Range(0.0, 100.0, positive=True),
    "min_size": Range(0, 4096, integer=True),
    "max_size": Range(0, 8192, integer=True),
    "score_threshold": Range(0.0, 1.0),
    "mask_threshold": Range(0.0, 1.0),
    "detections_per_img": Range(1, 1000, integer=True),
    "threads": Range(0, 256, integer=True),
    "band": Range(0.0, 1.0, positive=True),
    "edge_margin_px": Range(0, 4096, integer=True),
}
"""The range of every numeric setting (``docs/inputs.md``): kernels and margins a 4096-pixel image can use."""


KINDS = ("colour", "maskrcnn")
"""The segmenter kinds a ``segmenters`` entry may name."""

MAX_TEXT = 4096
"""The longest string setting (a checkpoint path)."""

Settings = TypeVar("Settings", bound=ColourConfig | MaskRCNNConfig | TrunkPointConfig)


def _read_fields(r: SectionReader, base: Settings) -> Settings:
    """``base`` with every field ``r``'s mapping holds replaced, each read by the type of its default.

    Numbers are checked against :data:`LIMITS`; fields that are not plain values
    (a colour segmenter's ``ranges``) are the caller's to read; keys that name no
    field are refused with a 'did you mean'.
    """
    changes: dict[str, Any] = {}
    for f in fields(base):
        name, default = f.name, getattr(base, f.name)
        limit = LIMITS.get(name, Range())
        if isinstance(default, bool):
            changes[name] = r.boolean(name, default)
        elif isinstance(default, int):
            low = 0 if limit.low is None else int(limit.low)
            changes[name] = r.integer(name, default, low=low, high=None if limit.high is None else int(limit.high))
        elif isinstance(default, float):
            changes[name] = r.number(name, default, low=limit.low, high=limit.high, positive=limit.positive)
        elif isinstance(default, str):
            changes[name] = r.text(name, default, max_length=MAX_TEXT)
    result = replace(base, **changes)
    _check_values(r, result)
    r.check_unknown()
    return result


def _check_values(r: SectionReader, config: Any) -> None:
    """The checks of names and across fields (each number's own range is in :data:`LIMITS`)."""
    if isinstance(config, MaskRCNNConfig):
        if config.variant and config.variant not in VARIANTS:
            r.bad("variant", f"must be one of {', '.join(VARIANTS)} (or empty: the checkpoint's); got {config.variant!r}", closest(config.variant, VARIANTS))
        if config.min_size and config.min_size < 32:
            r.bad("min_size", f"must be 0 (the checkpoint's) or >= 32, got {config.min_size}")
        if config.min_size and config.max_size and config.max_size < config.min_size:
            r.bad("max_size", f"must be 0 (the checkpoint's) or >= min_size ({config.min_size}), got {config.max_size}")
    elif isinstance(config, TrunkPointConfig):
        if config.method not in METHODS:
            r.bad("method", f"must be one of {', '.join(METHODS)}; got {config.method!r}", closest(config.method, METHODS))


def override(config: Settings, values: Mapping[str, Any], where: Position, problems: list[Diagnostic], name: str = "") -> Settings:
    """``config`` (a settings dataclass) with the fields in ``values`` replaced, read as a file's section is.

    ``values`` are keyword arguments or command-line options, every one positioned at
    ``where``; ``name`` is the section they stand for in messages (``segmenters.bark``).
    """
    return _read_fields(SectionReader.of(values, name, problems, where), config)


_HSV_HINT = "[h, s, v] integers on OpenCV's scale: h 0-179 (it halves the hue: 30 degrees is 15), s and v 0-255"


def _hsv(r: SectionReader, key: str) -> tuple[int, int, int] | None:
    """The HSV bound under ``key``, or None after recording what is wrong with it."""
    if not r.has(key):
        r.vector(key, 3)  # says it is missing
        return None
    before = len(r.problems)
    h, s, v = (int(x) for x in r.vector(key, 3, low=0, high=255, integer=True))
    if len(r.problems) > before:
        r.problems[before:] = [replace(problem, hint=_HSV_HINT) for problem in r.problems[before:]]
        return None
    if h > 179:
        value = r.data[key]
        r.problems.append(Diagnostic(value.pos_of(0) if isinstance(value, PosList) else r.data.pos_of(key), f"{r.name}.{key}[0] is a hue, must be <= 179, got {h}", _HSV_HINT))
        return None
    return (h, s, v)


def _ranges(r: SectionReader) -> tuple[HsvRange, ...]:
    """A colour segmenter's ``ranges``: a non-empty list of ``{low: [h, s, v], high: [h, s, v]}``, each with an optional ``above_ground: true``."""
    items = r.raw("ranges")
    if not isinstance(items, PosList) or not items:
        where = r.data.pos_of("ranges") if r.has("ranges") else r.data.pos
        r.problems.append(Diagnostic(where, f"{r.name}.ranges must be a non-empty list of {{low: [h, s, v], high: [h, s, v]}}, got {items!r}"[:200], "see config/perception.yaml"))
        return ()
    ranges = []
    for index, item in enumerate(items):
        bound = SectionReader(item, f"{r.name}.ranges[{index}]", r.problems, items.pos_of(index))
        low, high = _hsv(bound, "low"), _hsv(bound, "high")
        above_ground = bound.boolean("above_ground", False)
        bound.check_unknown()
        if low and high:
            ranges.append(HsvRange(low, high, above_ground))
    return tuple(ranges)


def _segmenter(r: SectionReader, name: str) -> ColourConfig | MaskRCNNConfig | None:
    before = len(r.problems)
    kind = r.choice("kind", KINDS)
    if len(r.problems) > before:
        return None
    if kind == "colour":
        ranges = _ranges(r)
        return _read_fields(r, ColourConfig(label=name, ranges=ranges))
    if kind == "maskrcnn":
        return _read_fields(r, MaskRCNNConfig())
    return None


def load_perception_config(path: str | Path | None = None) -> PerceptionConfig:
    """Read and validate a perception settings file (default: the built-in one)."""
    path = Path(path) if path is not None else default_config_path()
    data = load_yaml(path)
    if not isinstance(data, PosDict):
        raise VinumError(f"{path}: a perception config must be a mapping", where=Position(str(path)), hint="see config/perception.yaml")
    problems: list[Diagnostic] = []
    top = SectionReader(data, "", problems, data.pos)
    trunk_point = _read_fields(top.section("trunk_point"), TrunkPointConfig())
    section = top.section("segmenters", required=True)
    segmenters: dict[str, ColourConfig | MaskRCNNConfig] = {}
    for name in list(section.data):
        before = len(problems)
        entry = section.section(name)
        made = _segmenter(entry, str(name)) if len(problems) == before else None  # not a mapping: said once
        if made is not None:
            segmenters[str(name)] = made
    top.check_unknown()
    if problems:
        raise VinumError(problems)
    return PerceptionConfig(trunk_point=trunk_point, segmenters=segmenters, source=str(path))
