"""Approximate-time pairing of colour, depth and camera_info, as message_filters does.

A camera driver publishes colour, aligned depth and camera_info on three topics;
they arrive in any order and their stamps agree only approximately (the ZED stamps
depth a few ms after colour). :class:`ApproximateSync` keeps the last few messages
of each stream and, whenever a new one arrives, looks for one message per stream
whose stamps lie within ``slop`` seconds of each other; it returns the newest such
set and forgets everything older. The live adapter feeds it from its subscription
callbacks and bag replay from the bag, so both build the same frames.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from itertools import product
from typing import Any

__all__ = ["ApproximateSync"]


class ApproximateSync:
    """Match one message from each of ``streams`` with stamps within ``slop`` seconds."""

    def __init__(self, streams: Sequence[str], slop: float, queue_size: int = 10) -> None:
        if slop < 0:
            raise ValueError("slop must be >= 0")
        self.streams = tuple(streams)
        self.slop = slop
        self._queues: dict[str, deque[tuple[float, Any]]] = {s: deque(maxlen=queue_size) for s in self.streams}

    def add(self, stream: str, stamp: float, message: Any) -> dict[str, Any] | None:
        """Add ``message``; returns ``{stream: message}`` when a full set now matches, else None."""
        self._queues[stream].append((stamp, message))
        if any(not q for q in self._queues.values()):
            return None
        best: tuple[float, tuple[tuple[float, Any], ...]] | None = None
        for combo in product(*(self._queues[s] for s in self.streams)):
            stamps = [c[0] for c in combo]
            if max(stamps) - min(stamps) <= self.slop and (best is None or min(stamps) > best[0]):
                best = (min(stamps), combo)
        if best is None:
            return None
        newest = {s: c[0] for s, c in zip(self.streams, best[1])}
        for s in self.streams:  # drop the matched messages and everything older
            queue = self._queues[s]
            while queue and queue[0][0] <= newest[s]:
                queue.popleft()
        return {s: c[1] for s, c in zip(self.streams, best[1])}
