"""The perception settings file, ``config/perception.yaml``, read and checked.

It names the segmenters (``bark``, ``red_balls``, ``maskrcnn``, and any a user adds)
with their parameters, and how the trunk point is taken from a mask. Every problem
is reported as ``path:line:col`` with a hint, all problems of a file at once.
:func:`load_perception_config` reads the built-in file or a user's; the pipeline
then overrides single fields from ``make_detector(**options)`` or the command line.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.perception.colour import ColourConfig, HsvRange
from vinum_bt.perception.trunk_point import METHODS
from vinum_bt.resources import data_dir
from vinum_bt.validate import Range, check_number, number_hint
from vinum_bt.yamlpos import PosDict, PosList, load_yaml

__all__ = [
    "MaskRCNNConfig",
    "TrunkPointConfig",
    "PerceptionConfig",
    "load_perception_config",
    "default_config_path",
    "VARIANTS",
    "override",
]

VARIANTS = ("mobilenet_v3_lite", "mobilenet_v3", "resnet50_fpn_v2")
"""The Mask R-CNN variants: the CPU-trainable MobileNetV3 one with a slim FPN and heads,
torchvision's MobileNetV3-Large FPN layout, and torchvision's R50-FPN v2."""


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


def _convert(value: Any, kind: type, name: str, where: Position, problems: list[Diagnostic]) -> Any:
    """``value`` as ``kind`` (bool, int, float, str) within its :data:`LIMITS`, or a diagnostic and None."""
    if kind in (int, float):
        limit = LIMITS.get(name, Range())
        problem = check_number(value, low=limit.low, high=limit.high, positive=limit.positive, integer=kind is int)
        if problem:
            problems.append(Diagnostic(where, f"'{name}' {problem}", number_hint(value)))
            return None
        return kind(value)
    if not isinstance(value, kind):
        problems.append(Diagnostic(where, f"'{name}' must be a {kind.__name__}, got {value!r}"[:200]))
        return None
    if isinstance(value, str) and len(value) > 4096:
        problems.append(Diagnostic(where, f"'{name}' is {len(value)} characters long; at most 4096"))
        return None
    return value


def override(config: Any, values: dict[str, Any], where: Position, problems: list[Diagnostic]) -> Any:
    """``config`` (a settings dataclass) with the fields in ``values`` replaced, each type-checked.

    Values are positioned when they come from a file (a :class:`PosDict`); unknown
    names get a 'did you mean' hint.
    """
    known = {f.name: f for f in fields(config)}
    changes: dict[str, Any] = {}
    for name, value in values.items():
        pos = values.pos_of(name) if isinstance(values, PosDict) else where
        if name not in known:
            hint = closest(str(name), known) or f"known: {', '.join(known)}"
            problems.append(Diagnostic(pos, f"unknown setting '{name}' for {type(config).__name__}", hint))
            continue
        default = getattr(config, name)
        converted = _convert(value, type(default), name, pos, problems)
        if converted is not None:
            changes[name] = converted
    result = replace(config, **changes)
    _check_values(result, where, problems)
    return result


def _check_values(config: Any, where: Position, problems: list[Diagnostic]) -> None:
    """The checks across fields and of names (each number's own range is in :data:`LIMITS`)."""
    if isinstance(config, MaskRCNNConfig):
        if config.variant and config.variant not in VARIANTS:
            problems.append(Diagnostic(where, f"unknown Mask R-CNN variant '{config.variant}'", closest(config.variant, VARIANTS) or f"use one of {', '.join(VARIANTS)}"))
        if config.min_size and (config.min_size < 32 or (config.max_size and config.max_size < config.min_size)):
            problems.append(Diagnostic(where, "need min_size >= 32 (or 0) and max_size >= min_size (or 0)"))
    elif isinstance(config, TrunkPointConfig):
        if config.method not in METHODS:
            problems.append(Diagnostic(where, f"unknown trunk-point method '{config.method}'", closest(config.method, METHODS) or f"use one of {', '.join(METHODS)}"))


def _triple(value: Any, where: Position, problems: list[Diagnostic]) -> tuple[int, int, int] | None:
    if isinstance(value, list) and len(value) == 3 and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
        h, s, v = value
        if 0 <= h <= 179 and 0 <= s <= 255 and 0 <= v <= 255:
            return (h, s, v)
    problems.append(
        Diagnostic(where, f"an HSV bound must be [h, s, v] integers with h in 0-179 and s, v in 0-255, got {value!r}", "OpenCV's HSV scale halves the hue: 30 degrees is 15")
    )
    return None


def _without(entry: PosDict, *keys: str) -> PosDict:
    """A copy of ``entry`` without ``keys``, keeping the positions."""
    rest = PosDict({k: v for k, v in entry.items() if k not in keys})
    rest.pos, rest.key_pos, rest.value_pos = entry.pos, entry.key_pos, entry.value_pos
    return rest


def _colour(name: str, entry: PosDict, problems: list[Diagnostic]) -> ColourConfig | None:
    ranges_value = entry.get("ranges")
    if not isinstance(ranges_value, PosList) or not ranges_value:
        problems.append(
            Diagnostic(entry.key_pos_of("ranges") if "ranges" in entry else entry.pos, f"colour segmenter '{name}' needs 'ranges': a list of {{low: [h, s, v], high: [h, s, v]}}")
        )
        return None
    ranges = []
    for index, item in enumerate(ranges_value):
        pos = ranges_value.pos_of(index)
        if not (isinstance(item, PosDict) and set(item) == {"low", "high"}):
            problems.append(Diagnostic(pos, f"each range must be {{low: [h, s, v], high: [h, s, v]}}, got {item!r}"))
            continue
        low, high = _triple(item["low"], item.pos_of("low"), problems), _triple(item["high"], item.pos_of("high"), problems)
        if low and high:
            ranges.append(HsvRange(low, high))
    label = entry.get("label", name)
    base = ColourConfig(label=str(label), ranges=tuple(ranges))
    return override(base, _without(entry, "kind", "ranges", "label"), entry.pos, problems)


def load_perception_config(path: str | Path | None = None) -> PerceptionConfig:
    """Read and validate a perception settings file (default: the built-in one)."""
    path = Path(path) if path is not None else default_config_path()
    data = load_yaml(path)
    where = Position(str(path))
    if not isinstance(data, PosDict):
        raise VinumError(f"{path}: a perception config must be a mapping", where=where, hint="see config/perception.yaml")
    problems: list[Diagnostic] = []
    for key in data:
        if key not in ("trunk_point", "segmenters"):
            problems.append(Diagnostic(data.key_pos_of(key), f"unknown section '{key}'", closest(str(key), ("trunk_point", "segmenters")) or "sections: trunk_point, segmenters"))
    trunk = data.get("trunk_point", PosDict())
    trunk_config = TrunkPointConfig()
    if isinstance(trunk, PosDict):
        trunk_config = override(trunk_config, trunk, getattr(trunk, "pos", where), problems)
    else:
        problems.append(Diagnostic(data.pos_of("trunk_point"), "'trunk_point' must be a mapping"))
    segmenters: dict[str, ColourConfig | MaskRCNNConfig] = {}
    section = data.get("segmenters")
    if not isinstance(section, PosDict):
        problems.append(Diagnostic(data.pos_of("segmenters") if section is not None else where, "'segmenters' must be a mapping of name -> settings"))
        section = PosDict()
    for name, entry in section.items():
        if not isinstance(entry, PosDict):
            problems.append(Diagnostic(section.pos_of(name), f"segmenter '{name}' must be a mapping"))
            continue
        kind = entry.get("kind")
        if kind == "colour":
            made = _colour(str(name), entry, problems)
        elif kind == "maskrcnn":
            made = override(MaskRCNNConfig(), _without(entry, "kind"), entry.pos, problems)
        else:
            problems.append(Diagnostic(entry.pos_of("kind"), f"segmenter '{name}' has kind {kind!r}", "use kind: colour or kind: maskrcnn"))
            continue
        if made is not None:
            segmenters[str(name)] = made
    if problems:
        raise VinumError(problems)
    return PerceptionConfig(trunk_point=trunk_config, segmenters=segmenters, source=str(path))
