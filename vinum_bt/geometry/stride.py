"""The odometry's stride-length bias, learned from the walks the closed loop measured.

A legged robot's odometry misjudges its stride by a few percent, and by the same
amount all row long (a heavy robot on soft soil: HyQReal's profile draws a bias of 7.5 %
per run). The closed loop measures each walk's drift: the landmarks, seen before and
after, show where the robot truly went (:func:`vinum_bt.geometry.arrival.relocate`).
If the odometry believes it walked ``w`` while it truly walked ``s * w``, a landmark
seen after the walk lies ``(1 - s) * w`` from where it was seen before, in the
believed frame: the drift along the walk is ``(1 - s) |w|``, plus the foot slip's
random walk (its variance grows with ``|w|``).

:class:`StrideScale` keeps the estimate of ``s`` over the walks measured, each counted
by its length, with a prior worth ``prior_m`` metres of walking at ``s = 1`` (so one
slippery walk moves it little)::

    s = 1 - sum(drift_i . w_i / |w_i|) / (prior_m + sum |w_i|)

and :meth:`StrideScale.command` turns a wanted move into the move to command (divided
by ``s``), so the first walk to a vine lands nearer its goal; :meth:`StrideScale.drift` is
the drift it predicts for a walk no landmark measured: smaller first residuals,
fewer corrective steps, and a shorter error on the legs nothing can correct (the last
vine of a row, walked with no landmark after it). Nothing here imports py_trees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["StrideScale", "MIN_WALK"]

MIN_WALK = 0.3
"""Walks shorter than this (metres) teach nothing: their drift is slip, not stride."""


@dataclass(frozen=True)
class StrideScale:
    """The stride scale learned so far (1: the odometry is right); immutable, :meth:`learned` gives the next."""

    prior_m: float = 1.0
    drift_along_m: float = 0.0  # sum of each walk's drift along its direction
    walked_m: float = 0.0  # sum of the walks' lengths

    def __post_init__(self) -> None:
        if not self.prior_m > 0:
            raise ValueError(f"prior_m must be > 0, got {self.prior_m}")

    @property
    def scale(self) -> float:
        """How far the robot truly walks per metre its odometry counts (bounded to 0.5-1.5)."""
        return min(1.5, max(0.5, 1.0 - self.drift_along_m / (self.prior_m + self.walked_m)))

    def learned(self, walk: tuple[float, float], drift: tuple[float, float]) -> StrideScale:
        """This estimate with one more walk: ``walk`` as the odometry counted it, ``drift`` as the landmarks measured it (map metres).

        A walk shorter than :data:`MIN_WALK` leaves it unchanged.
        """
        length = math.hypot(*walk)
        if length < MIN_WALK:
            return self
        along = (drift[0] * walk[0] + drift[1] * walk[1]) / length
        return StrideScale(self.prior_m, self.drift_along_m + along, self.walked_m + length)

    def drift(self, walk: tuple[float, float]) -> tuple[float, float]:
        """The drift this scale predicts for ``walk`` (as the odometry counted it): where a landmark seen before it moves in the map frame."""
        k = 1.0 - self.scale
        return (k * walk[0], k * walk[1])

    def command(self, move: tuple[float, float]) -> tuple[float, float]:
        """The move to command so that the robot truly moves ``move``."""
        k = self.scale
        return (move[0] / k, move[1] / k)
