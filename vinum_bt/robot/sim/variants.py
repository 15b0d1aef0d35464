"""Scenario variants: a built-in scenario with some of its settings changed, written as a file.

Robustness benchmarks and tests need vineyards nobody shipped -- closer spacing,
another bark shade, a line of stakes, missing vines. :func:`derive` takes a scenario
(built-in name or path), merges ``changes`` into its YAML mapping (nested mappings
merge key by key, anything else replaces) and :func:`write_variant` writes the result
where :func:`~vinum_bt.robot.sim.scenario.load_scenario` reads it, so a variant is
validated exactly like a hand-written scenario.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from vinum_bt.resources import config_path

__all__ = ["derive", "write_variant"]


def _merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in changes.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def derive(base: str | Path, changes: dict[str, Any], name: str) -> dict[str, Any]:
    """The scenario mapping of ``base`` with ``changes`` merged in, named ``name``.

    Its description is ``changes``' own, else it names the base and what changed (the
    base's would describe a row the variant is not: "8 vines" on a row of 6).
    """
    data = yaml.safe_load(config_path("scenarios", base).read_text())
    described = f"{data.get('name', Path(base).stem)} with its {', '.join(sorted(changes))} changed" if changes else data.get("description", "")
    return _merge(data, {"description": described, **changes, "name": name})


def write_variant(path: str | Path, base: str | Path, changes: dict[str, Any], name: str | None = None) -> Path:
    """Write the variant of ``base`` to ``path`` (a ``.yaml`` file); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(yaml.safe_dump(derive(base, changes, name or out.stem), sort_keys=False))
    return out
