"""Robot profiles: the per-robot numbers the mission and the adapters need.

A profile is ``config/robots/<name>.yaml``. The mission reads the approach geometry
(the parallel offset ``d`` and the arm mount), the adapters read the rest (the
simulator its body, camera and error model; the ROS 2 adapter its topics). Values
are validated on load and every problem is reported as ``path:line:col``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, VinumError
from vinum_bt.resources import config_path
from vinum_bt.yamlpos import PosDict, load_yaml

__all__ = ["RobotProfile", "load_profile"]


@dataclass(frozen=True)
class RobotProfile:
    """The mission-facing part of a robot profile.

    ``approach_offset`` is the paper's *d*: the lateral distance from the trunk to the
    point beside it where the arm base should be. ``arm_mount`` is the arm base in the
    base frame (x forward, y left, metres). ``arm_side`` is the side of the body the
    arm works on (``left`` or ``right``): the vine must be on that side.
    ``raw`` keeps the whole parsed file for the adapters.
    """

    name: str
    approach_offset: float
    arm_mount: tuple[float, float]
    arm_side: str = "left"
    raw: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    source: str = ""


def load_profile(name_or_path: str | Path) -> RobotProfile:
    """Load and validate a robot profile by built-in name (``hyqreal``) or path."""
    path = config_path("robots", name_or_path)
    data = load_yaml(path)
    problems: list[Diagnostic] = []
    if not isinstance(data, PosDict):
        raise VinumError(f"{path}: a robot profile must be a mapping", hint="see config/robots/hyqreal.yaml")
    approach = data.get("approach")
    if not isinstance(approach, PosDict):
        problems.append(Diagnostic(data.key_pos_of("approach"), "missing 'approach' section", "add approach: {offset_d: ..., arm_mount: [x, y], arm_side: left}"))
        raise VinumError(problems)
    d = approach.get("offset_d")
    if not isinstance(d, (int, float)) or isinstance(d, bool) or d <= 0:
        problems.append(Diagnostic(approach.pos_of("offset_d"), f"approach.offset_d must be a positive number of metres, got {d!r}"))
    mount = approach.get("arm_mount", [0.0, 0.0])
    if not (isinstance(mount, list) and len(mount) == 2 and all(isinstance(v, (int, float)) for v in mount)):
        problems.append(Diagnostic(approach.pos_of("arm_mount"), f"approach.arm_mount must be [x, y] in metres, got {mount!r}"))
    side = approach.get("arm_side", "left")
    if side not in ("left", "right"):
        problems.append(Diagnostic(approach.pos_of("arm_side"), f"approach.arm_side must be 'left' or 'right', got {side!r}"))
    if problems:
        raise VinumError(problems)
    return RobotProfile(
        name=str(data.get("name", path.stem)),
        approach_offset=float(d),
        arm_mount=(float(mount[0]), float(mount[1])),
        arm_side=str(side),
        raw=data,
        source=str(path),
    )
