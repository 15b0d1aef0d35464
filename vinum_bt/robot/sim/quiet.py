"""Keep pybullet's start-up lines ("pybullet build time: ...", "argv[0]=") off the user's terminal.

pybullet prints them from C, straight to the process's stdout, when it is imported and
when a client connects; Python's ``sys.stdout`` never sees them. :func:`c_stdout_quiet`
points file descriptor 1 at /dev/null for the duration of a block.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["c_stdout_quiet"]


@contextmanager
def c_stdout_quiet() -> Iterator[None]:
    """Silence what C code writes to stdout inside the block (Python's own output is flushed first)."""
    try:
        fd = sys.__stdout__.fileno() if sys.__stdout__ is not None else 1
        saved = os.dup(fd)
    except (OSError, ValueError, AttributeError):  # no real stdout (an embedded interpreter)
        yield
        return
    sys.stdout.flush()
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), fd)
        try:
            yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)
