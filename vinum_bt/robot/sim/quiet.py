"""Keep pybullet's start-up lines ("pybullet build time: ...", "argv[0]=") off the user's terminal.

pybullet prints them from C, straight to the process's stdout and stderr, when it is
imported and when a client connects; Python's ``sys.stdout`` never sees them.
:func:`c_output_quiet` points file descriptors 1 and 2 at /dev/null for the duration of
a block (an exception raised inside still propagates, and Python prints it later).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["c_output_quiet"]


@contextmanager
def c_output_quiet() -> Iterator[None]:
    """Silence what C code writes to stdout and stderr inside the block (Python's own output is flushed first)."""
    try:
        fds = [stream.fileno() for stream in (sys.__stdout__, sys.__stderr__) if stream is not None]
        saved = [os.dup(fd) for fd in fds]
    except (OSError, ValueError, AttributeError):  # no real stdout/stderr (an embedded interpreter)
        yield
        return
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    with open(os.devnull, "wb") as null:
        for fd in fds:
            os.dup2(null.fileno(), fd)
        try:
            yield
        finally:
            for fd, copy in zip(fds, saved):
                os.dup2(copy, fd)
                os.close(copy)
