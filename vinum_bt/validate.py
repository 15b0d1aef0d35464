"""One validation layer for every value a user gives vinum.

Every input kind (robot profiles, scenarios and their faults, the perception
settings, ROS 2 parameter files, tree params from ``--config``/``--set``, and the
command-line numbers) checks its values here, so the rules are the same
everywhere:

* a number is a real YAML/CLI number (``true`` is not ``1``; ``1e6`` in YAML is a
  *string*, and the message says to write ``1.0e+6``), finite (no ``.nan``, no
  ``.inf``) and inside the range a real vineyard, robot and camera never leave
  (the limits are listed in ``docs/inputs.md``);
* a whole number is an ``int`` within its bounds (so 5000 digits are refused at once);
* a mapping's unknown keys are refused with a 'did you mean';
* every problem is a :class:`~vinum_bt.errors.Diagnostic` positioned where the
  user wrote the value (``file:line:col``, or the ``--set NAME=VALUE`` argument),
  all problems of one input collected before anything is built.

:func:`check_number` is the one rule; :class:`SectionReader` applies it (and the
others) to a positioned YAML mapping and is what every config file is read with;
:class:`Range` is a bound a tree port or a decorator parameter declares.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from vinum_bt.errors import Diagnostic, Position, closest, closest_name
from vinum_bt.yamlpos import PosDict, PosList

__all__ = ["Range", "check_number", "number_hint", "short_repr", "SectionReader", "MAX_DIGITS", "MAX_EXTENT", "MAX_SECONDS"]

MAX_DIGITS = 12
"""Whole numbers with more digits than this are refused (no input needs them)."""
MAX_EXTENT = 10_000.0
"""Metres: the largest coordinate anywhere in a simulated world (a 10 km vineyard)."""
MAX_SECONDS = 1_000_000.0
"""Seconds: the longest time any input may name (11.6 days)."""

_REQUIRED = object()
_NUMBERISH = re.compile(r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*$")


@dataclass(frozen=True)
class Range:
    """Inclusive bounds for a number; ``positive`` makes the lower bound exclusive at 0."""

    low: float | None = None
    high: float | None = None
    positive: bool = False
    integer: bool = False

    def problem(self, value: Any) -> str:
        """Why ``value`` is not a number in this range ('' when it is)."""
        return check_number(value, low=self.low, high=self.high, positive=self.positive, integer=self.integer)

    def text(self) -> str:
        """The range as people read it: ``> 0 and <= 60``."""
        parts = ["> 0" if self.positive else ""]
        if self.low is not None and not (self.positive and self.low <= 0):
            parts.append(f">= {_fmt(self.low)}")
        if self.high is not None:
            parts.append(f"<= {_fmt(self.high)}")
        return " and ".join(p for p in parts if p) or "any finite number"


def _fmt(value: float) -> str:
    return str(int(value)) if float(value).is_integer() and abs(value) < 1e15 else repr(value)


def number_hint(value: Any) -> str:
    """How to write ``value`` as a number when it looks like one but is not (YAML's ``1e6``)."""
    if isinstance(value, str) and _NUMBERISH.match(value):
        try:
            return f"YAML reads {value.strip()} as text; write it as {float(value):.1e}".replace("e+0", "e+").replace("e-0", "e-")
        except ValueError:
            return ""
    return ""


def check_number(
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    positive: bool = False,
    integer: bool = False,
) -> str:
    """Why ``value`` is not an acceptable number ('' when it is).

    ``integer`` asks for a whole number; otherwise ints and floats are both numbers.
    NaN and infinities are never accepted.
    """
    if isinstance(value, bool):
        return f"must be a {'whole number' if integer else 'number'}, got {value!r}"
    if integer:
        if not isinstance(value, int):
            return f"must be a whole number, got {short_repr(value)}"
    elif not isinstance(value, (int, float)):
        return f"must be a number, got {short_repr(value)}"
    if isinstance(value, int) and abs(value) >= 10**MAX_DIGITS:
        return f"is far too large ({len(str(abs(value)))} digits)"
    if isinstance(value, float) and not math.isfinite(value):
        return f"must be a finite number, got {value}"
    if positive and value <= 0:
        return f"must be positive, got {value}"
    if low is not None and value < low:
        return f"must be >= {_fmt(low)}, got {value}"
    if high is not None and value > high:
        return f"must be <= {_fmt(high)}, got {value}"
    return ""


def short_repr(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a 50 MB string is not echoed back)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def _empty(pos: Position) -> PosDict:
    data = PosDict()
    data.pos, data.key_pos, data.value_pos = pos, {}, {}
    return data


def _positioned(values: Mapping[str, Any], where: Position) -> PosDict:
    data = _empty(where)
    data.update({key: _positioned(value, where) if isinstance(value, Mapping) else value for key, value in values.items()})
    return data


class SectionReader:
    """Typed access to one positioned YAML mapping, collecting problems instead of raising.

    ``name`` is the dotted section name used in messages (``camera.noise``);
    ``problems`` is shared by all readers of one file. Each getter returns the value,
    or the default when the key is absent or bad (after recording a diagnostic).
    Numbers are always checked finite; ``low``/``high`` are the limits of
    ``docs/inputs.md``.
    """

    def __init__(self, data: Any, name: str, problems: list[Diagnostic], where: Position) -> None:
        if data is None:
            data = _empty(where)
        elif not isinstance(data, PosDict):
            problems.append(Diagnostic(where, f"'{name}' must be a mapping, got {short_repr(data)}"))
            data = _empty(where)
        self.data: PosDict = data
        self.name = name
        self.problems = problems
        self._used: set[str] = set()
        self._missing: dict[str, Diagnostic] = {}  # required keys and sections not there: a typo's unknown key replaces its line

    @classmethod
    def of(cls, values: Mapping[str, Any], name: str, problems: list[Diagnostic], where: Position) -> SectionReader:
        """A reader over plain values (keyword arguments, command-line options), every one positioned at ``where``.

        Nested mappings become sections, as in a file.
        """
        return cls(_positioned(values, where), name, problems, where)

    def _label(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def _fetch(self, key: str, default: Any) -> tuple[bool, Any]:
        self._used.add(key)
        if key in self.data:
            return True, self.data[key]
        if default is _REQUIRED:
            self._missing[key] = Diagnostic(self.data.pos, f"missing '{self._label(key)}'", f"add '{key}:' to this section")
            self.problems.append(self._missing[key])
        return False, default

    def bad(self, key: str, message: str, hint: str = "") -> None:
        """Record a problem with the value under ``key``."""
        self.problems.append(Diagnostic(self.data.pos_of(key), f"{self._label(key)} {message}", hint))

    def has(self, key: str) -> bool:
        """True when ``key`` is present."""
        return key in self.data

    def number(self, key: str, default: Any = _REQUIRED, *, low: float | None = None, high: float | None = None, positive: bool = False) -> float:
        """A finite real number, optionally within ``[low, high]`` or strictly positive."""
        present, value = self._fetch(key, default)
        if not present:
            return 0.0 if value is _REQUIRED else value
        problem = check_number(value, low=low, high=high, positive=positive)
        if problem:
            self.bad(key, problem, number_hint(value))
            return 0.0 if default is _REQUIRED else default
        return float(value)

    def integer(self, key: str, default: Any = _REQUIRED, *, low: int = 0, high: int | None = None) -> int:
        """A whole number within ``[low, high]``."""
        present, value = self._fetch(key, default)
        if not present:
            return 0 if value is _REQUIRED else value
        problem = check_number(value, low=low, high=high, integer=True)
        if problem:
            self.bad(key, problem, number_hint(value))
            return 0 if default is _REQUIRED else default
        return value

    def vector(self, key: str, length: int, default: Any = _REQUIRED, *, low: float | None = None, high: float | None = None, integer: bool = False) -> tuple[float, ...]:
        """A list of ``length`` finite numbers (each within ``[low, high]``, and whole if ``integer``)."""
        present, value = self._fetch(key, default)
        zero = tuple([0.0] * length)
        fallback = zero if default in (_REQUIRED, None) else tuple(float(v) for v in default)
        if not present:
            return zero if value is _REQUIRED else tuple(float(v) for v in value)
        if not (isinstance(value, list) and len(value) == length):
            self.bad(key, f"must be a list of {length} numbers, got {short_repr(value)}", f"write e.g. {key}: {list(zero)}")
            return fallback
        ok = True
        for i, item in enumerate(value):
            problem = check_number(item, low=low, high=high, integer=integer)
            if problem:
                where = value.pos_of(i) if isinstance(value, PosList) else self.data.pos_of(key)
                self.problems.append(Diagnostic(where, f"{self._label(key)}[{i}] {problem}", number_hint(item)))
                ok = False
        return tuple(float(v) for v in value) if ok else fallback

    def text(self, key: str, default: Any = _REQUIRED, *, max_length: int = 1000) -> str:
        """A string (at most ``max_length`` characters)."""
        present, value = self._fetch(key, default)
        if not present:
            return "" if value is _REQUIRED else value
        if not isinstance(value, str):
            self.bad(key, f"must be a string, got {short_repr(value)}")
            return "" if default is _REQUIRED else default
        if len(value) > max_length:
            self.bad(key, f"is {len(value)} characters long; at most {max_length}")
            return "" if default is _REQUIRED else default
        return value

    def choice(self, key: str, options: Iterable[str], default: Any = _REQUIRED) -> str:
        """One of ``options``."""
        options = list(options)
        value = self.text(key, default)
        if key in self.data and isinstance(self.data[key], str) and value not in options:
            self.bad(key, f"must be one of {', '.join(options)}; got {short_repr(value)}", closest(value, options))
            return options[0] if default is _REQUIRED else default
        return value

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        """true or false."""
        present, value = self._fetch(key, default)
        if not present:
            return False if value is _REQUIRED else value
        if not isinstance(value, bool):
            self.bad(key, f"must be true or false, got {short_repr(value)}")
            return False if default is _REQUIRED else default
        return value

    def section(self, key: str, *, required: bool = False) -> SectionReader:
        """The nested mapping under ``key`` (an empty one when absent and not required)."""
        self._used.add(key)
        if key not in self.data and required:
            self._missing[key] = Diagnostic(self.data.pos, f"missing section '{self._label(key)}'", f"add '{key}:' here")
            self.problems.append(self._missing[key])
        return SectionReader(self.data.get(key), self._label(key), self.problems, self.data.pos_of(key))

    def raw(self, key: str, default: Any = None) -> Any:
        """The value under ``key`` unchecked (for lists of mappings the caller walks)."""
        self._used.add(key)
        return self.data.get(key, default)

    def check_unknown(self, extra: Iterable[str] = ()) -> None:
        """Record every key that no getter asked for (typos) with a 'did you mean'.

        A misspelt required key is one problem, not two: its 'unknown key' line (with the
        'did you mean') replaces the 'missing' line of the key it was meant to be.
        """
        known = self._used | set(extra)
        for key in self.data:
            if key not in known:
                meant = closest_name(str(key), known)
                if meant in self._missing:
                    missing = self._missing.pop(meant)
                    self.problems[:] = [problem for problem in self.problems if problem is not missing]
                hint = f"did you mean '{meant}'?" if meant else f"known keys: {', '.join(sorted(known))}"
                self.problems.append(Diagnostic(self.data.key_pos_of(key), f"unknown key '{self._label(str(key))}'", hint))
