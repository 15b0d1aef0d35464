"""Argument types shared by the command modules: values argparse checks with a clear message.

Each applies :func:`vinum_bt.validate.check_number`, the rule every input kind uses:
finite, within its range (the limits of ``docs/inputs.md``), whole where a count is
meant. argparse prints the refusal as one line and exits 2.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from vinum_bt.validate import MAX_DIGITS, MAX_SECONDS, check_number

__all__ = ["positive", "number", "speed", "MAX_RATE_HZ", "MAX_SPEED", "SEED"]

MAX_RATE_HZ = 1000.0
"""The fastest tick rate: a behaviour tree ticked faster than this does nothing more."""

MAX_SPEED = 1000.0
"""The fastest pace ``--speed`` takes: no simulator here runs near it (0 asks for as fast as it goes)."""


def number(kind: type = float, *, low: float | None = None, high: float | None = None, positive: bool = False) -> Callable[[str], float]:
    """An argparse ``type=`` accepting a finite ``kind`` (``float`` or ``int``) within ``[low, high]``."""
    noun = "whole number" if kind is int else "number"

    def parse(text: str) -> float:
        if len(text) > MAX_DIGITS + 8:
            raise argparse.ArgumentTypeError(f"'{text[:20]}...' ({len(text)} characters) is not a usable {noun}")
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a {noun}") from None
        problem = check_number(value, low=low, high=high, positive=positive, integer=kind is int)
        if problem:
            raise argparse.ArgumentTypeError(problem)
        return value

    return parse


def speed(text: str) -> float:
    """An argparse ``type=`` for ``--speed``: times real time, 0 meaning as fast as possible."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not 0 <= value <= MAX_SPEED:
        raise argparse.ArgumentTypeError(f"must be 0 (as fast as possible) or up to {MAX_SPEED:g} times real time, got {text}")
    return value


def positive(kind: type = float, high: float = MAX_SECONDS) -> Callable[[str], float]:
    """An argparse ``type=`` accepting only positive finite ``kind`` values up to ``high``."""
    return number(kind, positive=True, high=high if math.isfinite(high) else None)


SEED = number(int, low=0, high=2**32 - 1)
"""A random seed: what numpy's generators take (0 to 2**32 - 1)."""
