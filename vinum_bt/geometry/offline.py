"""The vines and the row found in recorded frames: the mission's filter and row fit, without a tree.

``vinum detect --bag`` and the replay tests run the mission's own pieces over a
sequence of frames (from a bag, or collected live from the simulator): every frame
goes through a trunk detector (anything with ``detect(frame)``, e.g.
:func:`vinum_bt.perception.pipeline.make_detector`), every detection into the row's
clustering filter (Algorithm 1, :class:`vinum_bt.geometry.clustering.ClusterFilter`),
and the confirmed vines into the row fit (:func:`vinum_bt.geometry.rowfit.fit_row`).
Pure: the frames and the detector come from the caller (a progress bar too, by
wrapping ``frames``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Protocol

from vinum_bt.frames import RGBDFrame
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.rowfit import RowFit, fit_row
from vinum_bt.types import Pose2D, TrunkDetection, VineTrack

__all__ = ["Detector", "VinesFound", "find_vines"]


class Detector(Protocol):
    """What :func:`find_vines` needs of a trunk detector."""

    def detect(self, frame: RGBDFrame) -> list[TrunkDetection]: ...


@dataclass
class VinesFound:
    """What the frames showed: every detection, the filter's tracks, the confirmed vines, the row."""

    frames: int = 0
    detections: list[TrunkDetection] = field(default_factory=list)
    tracks: list[VineTrack] = field(default_factory=list)
    confirmed: list[VineTrack] = field(default_factory=list)
    row: RowFit | None = None
    path: list[Pose2D] = field(default_factory=list)


def find_vines(frames: Iterable[RGBDFrame], detector: Detector, *, radius: float = 0.3, min_hits: int = 2, row_method: str = "determinant") -> VinesFound:
    """Run ``detector`` over ``frames``, cluster the detections, fit the row.

    ``path`` holds the camera's ground position per frame (for plots); the row is fitted
    from the last camera position, as the mission fits it from where the robot stands.
    """
    cluster = ClusterFilter(radius, min_hits)
    found = VinesFound()
    for frame in frames:
        detections = detector.detect(frame)
        cluster.update_many(detections)
        found.detections.extend(detections)
        found.frames += 1
        T = frame.T_map_camera
        found.path.append(Pose2D(float(T[0, 3]), float(T[1, 3])))
    found.tracks = cluster.tracks()
    found.confirmed = cluster.confirmed()
    if found.path and found.confirmed:
        found.row = fit_row(found.confirmed, found.path[-1], method=row_method)
    return found
