"""What viewers see of the blackboard: the values behind the tree's ports, as short text.

The dashboard's node details show, for each port of a node, the blackboard key it is
wired to *and the value there now*. :class:`PortValues` watches every key a port of the
tree names and, once per tick, reports the keys whose text changed since the last tick
(the first call reports them all), so the event log carries each value once per change,
not once per tick; :class:`vinum_bt.trial.TrialState` folds the changes back into
the full picture for every frame. :func:`brief` is the text: a number rounded, a vine or
pose as its id and coordinates, a collection as its size, at most :data:`MAX_CHARS`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable
from dataclasses import fields, is_dataclass
from typing import Any

import py_trees

__all__ = ["MAX_CHARS", "PortValues", "brief"]

MAX_CHARS = 80
_UNSET = "(not set)"


def _number(value: float) -> str:
    if not math.isfinite(value):
        return str(value)
    return f"{value:.3g}" if abs(value) < 1e-3 and value else f"{value:.3f}".rstrip("0").rstrip(".")


def _scalar(value: Any) -> str | None:
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, str):
        return value
    return None


def brief(value: Any) -> str:
    """A one-line text of a blackboard value, at most :data:`MAX_CHARS` characters."""
    text = _scalar(value)
    if text is None and is_dataclass(value) and not isinstance(value, type):
        parts = []
        for f in fields(value):
            shown = _scalar(getattr(value, f.name))
            if shown is not None:
                parts.append(f"{f.name}={shown}")
            elif is_dataclass(getattr(value, f.name)):
                parts.append(f"{f.name}=({brief(getattr(value, f.name))})")
        text = f"{type(value).__name__}({', '.join(parts)})"
    elif text is None and isinstance(value, (list, tuple, set, frozenset, dict)):
        text = f"{type(value).__name__} of {len(value)}"
    elif text is None:
        size = getattr(value, "__len__", None)
        text = f"{type(value).__name__} of {size()}" if callable(size) else type(value).__name__
    return text if len(text) <= MAX_CHARS else text[: MAX_CHARS - 1] + "…"


class PortValues:
    """The blackboard keys named by ``ports`` (port name -> key, per node), watched for changes."""

    def __init__(self, ports: Iterable[dict[str, str]]) -> None:
        self.keys = sorted({key for node_ports in ports for key in node_ports.values()})
        self._last: dict[str, str] = {}
        self._constant = {key for key in self.keys if key.endswith("__const")}  # py_trees' literal ports

    def changes(self) -> dict[str, str]:
        """``{key: text}`` of every key whose value reads differently from last time."""
        storage = py_trees.blackboard.Blackboard.storage
        changed: dict[str, str] = {}
        for key in self.keys:
            if key in self._constant and self._last.get(key, _UNSET) != _UNSET:
                continue
            text = brief(storage[key]) if key in storage else _UNSET
            if self._last.get(key) != text:
                self._last[key] = changed[key] = text
        return changed
