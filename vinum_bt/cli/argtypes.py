"""Argument types shared by the command modules: values argparse checks with a clear message."""

from __future__ import annotations

import argparse
from collections.abc import Callable

__all__ = ["positive", "speed"]


def positive(kind: type = float) -> Callable[[str], float]:
    """An argparse ``type=`` accepting only positive ``kind`` values (``float`` or ``int``)."""
    noun = "whole number" if kind is int else "number"

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a {noun}") from None
        if value <= 0:
            raise argparse.ArgumentTypeError(f"must be positive, got {text}")
        return value

    return parse


def speed(text: str) -> float:
    """An argparse ``type=`` for ``--speed``: times real time, 0 meaning as fast as possible."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be 0 (as fast as possible) or more, got {text}")
    return value
