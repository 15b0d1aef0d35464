"""Seeing trunks: the robot's newest RGB-D frame -> map-frame trunk detections.

:class:`TrunkSensing` is the shared, non-blocking way to get detections (used by
``DetectTrunks`` and ``InitialSearch``): the detector is built once per run and
configuration (:func:`vinum_bt.perception.pipeline.make_detector`, from the perception
file in ``context.services["perception_config"]`` when ``vinum run --perception-config``
gave one) and cached in the mission context's services, a fast (colour) detector runs
on the tick, and a slow one (Mask R-CNN on a CPU) runs in a :class:`~vinum_bt.perception.pipeline.BackgroundDetector`:
the frame is submitted on one tick and the result collected on a later one, so a tick
never waits for a forward pass; the last result collected is shown to viewers as
``detector`` (segmenter, results so far, trunks found, wall-clock latency of the frame).
On a simulated robot (:class:`~vinum_bt.robot.interface.Steppable`) a poll waits up
to :data:`SIM_PACE_S` for a busy detector, so simulated time does not race ahead of
a forward pass (a 0.5 s pass costs about 0.5 s of mission time, as on a robot).
Each frame is processed at most once (by its stamp). ``DetectTrunks`` with ``relaxed``
detects with the segmenter's thresholds relaxed (:meth:`~vinum_bt.perception.pipeline.TrunkDetector.relaxed`;
the gap re-look, ``behaviours/gap_relook.py``), a detector of its own in the cache.
"""

from __future__ import annotations

import math
from typing import Any

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.perception.pipeline import BackgroundDetector, TrunkDetector, make_detector
from vinum_bt.robot.interface import Steppable
from vinum_bt.runner.context import MissionContext
from vinum_bt.types import TrunkDetection

__all__ = ["TrunkSensing", "sensing_from_ports", "DetectTrunks", "DETECTOR_PORTS", "SIM_PACE_S"]

SIM_PACE_S = 0.1
"""On a simulated robot, how long a poll waits for a busy background detector (one tick
at 10 Hz): the simulation then runs no faster than real time while the detector
thinks, as a real robot's clock would, and a tick still never waits longer."""

DETECTOR_PORTS = {
    "segmenter": PortInformation(str, description="segmenter: bark (simulated bark colour), red_balls (the lab), maskrcnn", default_value="bark"),
    "trunk_point": PortInformation(str, description="pixel taken per mask: center (the paper), lower_band, bottom_center", default_value="lower_band"),
    "detector_options": PortInformation(dict, description="segmenter settings overriding config/perception.yaml (e.g. checkpoint, score_threshold)", default_value={}),
}


class TrunkSensing:
    """Non-blocking detections from ``context.robot``'s newest frame with one configured detector."""

    def __init__(self, context: MissionContext, segmenter: str, trunk_point: str, options: dict[str, Any], relaxed: bool = False) -> None:
        self.context = context
        key = (segmenter, trunk_point, repr(sorted(options.items())), relaxed)
        cache: dict[tuple[str, str, str, bool], TrunkDetector | BackgroundDetector] = context.services.setdefault("detectors", {})
        if key not in cache:
            detector = make_detector(segmenter, trunk_point, config=context.services.get("perception_config"), **options)
            if relaxed:
                detector = detector.relaxed()
            cache[key] = BackgroundDetector(detector) if detector.slow else detector
        self.detector = cache[key]
        self._last_stamp = -math.inf

    def poll(self) -> list[TrunkDetection] | None:
        """Detections from a frame not seen before, or None while there is none yet."""
        frame = self.context.robot.frame()
        if isinstance(self.detector, BackgroundDetector):
            if self.detector.busy and isinstance(self.context.adapter, Steppable):
                # simulated time must not run ahead of a detector thinking in wall time
                self.detector.wait(SIM_PACE_S)
            result = self.detector.poll()
            if result is not None:
                self.context.show(
                    "detector", {"segmenter": self.detector.detector.source, "results": self.detector.results, "trunks": len(result), "latency_s": self.detector.latency}
                )
                return result
            if frame is not None and frame.stamp > self._last_stamp and self.detector.submit(frame):
                self._last_stamp = frame.stamp
            return None
        if frame is None or frame.stamp <= self._last_stamp:
            return None
        self._last_stamp = frame.stamp
        return self.detector.detect(frame)


def sensing_from_ports(leaf: MissionLeaf, relaxed: bool = False) -> TrunkSensing:
    """The :class:`TrunkSensing` configured by a leaf's :data:`DETECTOR_PORTS` (``relaxed``: with its thresholds relaxed)."""
    return TrunkSensing(leaf.context, leaf.get_input("segmenter"), leaf.get_input("trunk_point"), dict(leaf.get_input("detector_options")), relaxed)


class DetectTrunks(MissionLeaf):
    """Detect trunks in the next new camera frame (RUNNING until one is processed)."""

    INPUT_PORTS = {
        **DETECTOR_PORTS,
        "timeout": PortInformation(float, description="mission seconds to wait for a frame and its detections before FAILURE", default_value=10.0),
        "relaxed": PortInformation(
            bool, description="relax the segmenter's thresholds (the whole bark range, smaller blobs): a second look where a vine is expected", default_value=False
        ),
    }
    OUTPUT_PORTS = {
        "detections": PortInformation(list[TrunkDetection], description="trunks seen in the frame, map frame, best score first"),
    }

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name, context, **kwargs)
        self._sensing: TrunkSensing | None = None
        self._started = 0.0

    def initialise(self) -> None:
        if self._sensing is None:
            self._sensing = sensing_from_ports(self, relaxed=bool(self.get_input("relaxed")))
        self._started = self.context.now()

    def update(self) -> Status:
        assert self._sensing is not None
        detections = self._sensing.poll()
        if detections is None:
            waited = self.context.now() - self._started
            if waited >= float(self.get_input("timeout")):
                self.feedback_message = f"no detections after {waited:.1f} s"
                return Status.FAILURE
            self.feedback_message = "waiting for a frame"
            return Status.RUNNING
        self._set_output("detections", detections)
        self.context.show("detections", detections)
        self.feedback_message = f"{len(detections)} trunk(s)"
        return Status.SUCCESS
