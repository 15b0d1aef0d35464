"""From an RGB-D frame to trunk detections in the map frame, on or off the tick thread.

:class:`TrunkDetector` chains the pieces of section III.B: segment the colour image
(any :class:`~vinum_bt.perception.segmenter.Segmenter`), take one point per mask
(:mod:`~vinum_bt.perception.trunk_point`, depth from the integral-image reliable
depth of Algorithm 2), deproject it with the frame's intrinsics and distortion,
express it in ``map`` with ``T_map_camera``, and optionally push it from the visible
surface to the trunk axis (half the mask's metric width, horizontally away from the
camera: trunks stand upright).

:func:`make_detector` builds one by segmenter name from ``config/perception.yaml``
with single settings overridden by keyword. A slow segmenter (Mask R-CNN on a CPU)
must never block a behaviour-tree tick, so :class:`BackgroundDetector` runs
``detect`` on a worker thread: a leaf ``submit``\\ s a frame and ``poll``\\ s on later
ticks.

    detector = make_detector("bark")
    detections = detector.detect(robot.frame())
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.frames import RGBDFrame
from vinum_bt.perception.colour import ColourConfig, ColourSegmenter
from vinum_bt.perception.config import MaskRCNNConfig, PerceptionConfig, TrunkPointConfig, load_perception_config, override
from vinum_bt.perception.deproject import camera_to_map, deproject
from vinum_bt.perception.depth import ReliableDepth
from vinum_bt.perception.ground import clear_of_ground
from vinum_bt.perception.segmenter import Instance, Segmenter
from vinum_bt.perception.trunk_point import trunk_pixel
from vinum_bt.types import TrunkDetection

__all__ = ["TrunkDetector", "BackgroundDetector", "make_detector", "make_segmenter", "segment_frame"]


def segment_frame(segmenter: Segmenter, frame: RGBDFrame) -> list[Instance]:
    """``segmenter``'s instances in ``frame``: a colour segmenter with ``above_ground`` ranges also gets the pixels standing clear of the ground."""
    if isinstance(segmenter, ColourSegmenter) and segmenter.needs_ground:
        return segmenter.segment(frame.rgb, clear_of_ground(frame, segmenter.config.ground_clearance_m, segmenter.config.ground_range_m))
    return segmenter.segment(frame.rgb)


class TrunkDetector:
    """Segmenter + trunk point + deprojection: ``detect(frame)`` -> map-frame detections.

    ``labels`` are the instance classes kept (empty keeps all); ``source`` names the
    detector in each :class:`~vinum_bt.types.TrunkDetection`.
    """

    def __init__(self, segmenter: Segmenter, trunk_point: TrunkPointConfig = TrunkPointConfig(), labels: tuple[str, ...] = (), source: str = "") -> None:
        self.segmenter = segmenter
        self.trunk_point = trunk_point
        self.labels = labels
        self.source = source or segmenter.name

    @property
    def slow(self) -> bool:
        """True when one ``detect`` may take longer than a tick (run it in a :class:`BackgroundDetector`)."""
        return bool(self.segmenter.slow)

    def relaxed(self) -> TrunkDetector:
        """This detector with its segmenter's thresholds relaxed (a colour segmenter's
        :meth:`~vinum_bt.perception.colour.ColourSegmenter.relaxed`; any other unchanged):
        for a second look where a vine is expected."""
        segmenter = self.segmenter.relaxed() if isinstance(self.segmenter, ColourSegmenter) else self.segmenter
        return TrunkDetector(segmenter, self.trunk_point, self.labels, self.source)

    def detect(self, frame: RGBDFrame) -> list[TrunkDetection]:
        """The trunks seen in ``frame``, best score first.

        A colour segmenter with ``above_ground`` ranges gets the frame's pixels that
        stand clear of the ground (:func:`segment_frame`).
        """
        return self.locate(frame, segment_frame(self.segmenter, frame))

    def locate(self, frame: RGBDFrame, instances: list[Instance]) -> list[TrunkDetection]:
        """Map-frame detections of ``instances`` segmented in ``frame``, best score first.

        Instances of other labels, masks cut by the left or right image edge (within
        ``edge_margin_px``: the centre of a cut-off trunk is not its centre) and masks
        without valid depth are dropped.
        """
        width = frame.shape[1]
        margin = self.trunk_point.edge_margin_px
        instances = [i for i in instances if (not self.labels or i.label in self.labels) and i.box[0] >= margin and i.box[2] <= width - margin]
        if not instances:
            return []
        reliable = ReliableDepth(frame.depth)
        fx = float(np.asarray(frame.K)[0, 0])
        detections = []
        for instance in instances:
            pixel = trunk_pixel(self.trunk_point.method, instance.mask, frame.depth, reliable, self.trunk_point.band, instance.box, frame.K)
            if not (math.isfinite(pixel.depth) and pixel.depth > 0.0):
                continue
            point = deproject(np.array([[pixel.u, pixel.v]]), np.array([pixel.depth]), frame.K, frame.distortion)[0]
            x, y, z = camera_to_map(point[None, :], frame.T_map_camera)[0]
            if self.trunk_point.axis_correction:
                # the axis of an upright trunk is one radius behind its visible surface,
                # horizontally away from the camera
                radius = 0.5 * pixel.width_px * pixel.depth / fx
                away = np.array([x, y]) - np.asarray(frame.T_map_camera)[:2, 3]
                x, y = np.array([x, y]) + radius * away / max(float(np.linalg.norm(away)), 1e-9)
            detections.append(
                TrunkDetection(
                    stamp=float(frame.stamp),
                    x=float(x),
                    y=float(y),
                    z=float(z),
                    score=float(instance.score),
                    source=self.source,
                    range_m=float(np.linalg.norm(np.array([x, y, z]) - np.asarray(frame.T_map_camera)[:3, 3])),
                )
            )
        detections.sort(key=lambda d: -d.score)
        return detections


class BackgroundDetector:
    """Runs a :class:`TrunkDetector` on one worker thread so a tick never waits for it.

    ``submit(frame)`` starts a detection unless one is running (then it returns False);
    ``poll()`` returns the finished detections once (None until then). An exception
    in the worker is re-raised by the ``poll`` that would have returned its result.
    ``latency`` is the wall-clock seconds the last finished detection took, ``results``
    how many have finished.
    """

    def __init__(self, detector: TrunkDetector) -> None:
        self.detector = detector
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._result: list[TrunkDetection] | None = None
        self._error: BaseException | None = None
        self.latency = math.nan
        self.results = 0

    @property
    def busy(self) -> bool:
        """True while a submitted frame is being processed."""
        return self._thread is not None and self._thread.is_alive()

    def submit(self, frame: RGBDFrame) -> bool:
        """Start detecting in ``frame``; False (and nothing started) while still busy."""
        with self._lock:
            if self.busy:
                return False
            self._result, self._error = None, None
            # not a daemon: the process waits for the one frame in flight before it exits (torch
            # torn down under a running forward pass aborts it: "terminate called without an active exception")
            self._thread = threading.Thread(target=self._work, args=(frame,), name="vinum-detector", daemon=False)
            self._thread.start()
            return True

    def _work(self, frame: RGBDFrame) -> None:
        started = time.perf_counter()
        try:
            result = self.detector.detect(frame)
        except BaseException as exc:  # handed to the tick thread by poll()
            with self._lock:
                self._error = exc
            return
        with self._lock:
            self._result = result
            self.latency = time.perf_counter() - started
            self.results += 1

    def poll(self) -> list[TrunkDetection] | None:
        """The detections of the last submitted frame once ready (each result once), else None."""
        with self._lock:
            if self._error is not None:
                error, self._error = self._error, None
                raise error
            result, self._result = self._result, None
            return result

    def wait(self, timeout: float | None = None) -> None:
        """Block until the current detection finishes (for tools and tests, never in a tick)."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)


def make_segmenter(name: str, config: PerceptionConfig | None = None, **options: Any) -> Segmenter:
    """The segmenter ``name`` from the perception config, with settings overridden by ``options``."""
    config = config or load_perception_config()
    if name not in config.segmenters:
        hint = closest(name, config.segmenters) or f"configured segmenters: {', '.join(config.segmenters)}"
        raise VinumError(f"unknown segmenter '{name}'", where=Position(config.source), hint=hint)
    settings = config.segmenters[name]
    problems: list[Diagnostic] = []
    settings = override(settings, {k: str(v) if isinstance(v, Path) else v for k, v in options.items()}, Position(config.source), problems, f"segmenters.{name}")
    if problems:
        raise VinumError(problems)
    if isinstance(settings, ColourConfig):
        return ColourSegmenter(settings, name=name)
    assert isinstance(settings, MaskRCNNConfig)
    from vinum_bt.perception.maskrcnn import MaskRCNNSegmenter  # torch only when a Mask R-CNN is asked for

    return MaskRCNNSegmenter(settings, name=name)


def make_detector(segmenter: str, trunk_point: str | None = None, *, config: PerceptionConfig | str | Path | None = None, **options: Any) -> TrunkDetector:
    """A :class:`TrunkDetector` for the configured ``segmenter`` (``bark``, ``red_balls``, ``maskrcnn``).

    ``trunk_point`` picks the method (``center``, ``lower_band``, ``bottom_center``;
    None or ``""``: the config's, ``center``); ``options`` override the segmenter's
    settings, e.g. ``checkpoint=``, ``variant=``, ``device=``, ``min_size=``,
    ``score_threshold=``, ``mask_threshold=``, ``detections_per_img=`` for Mask R-CNN.
    ``config`` is a perception config (or its path); default the built-in file.
    """
    if not isinstance(config, PerceptionConfig):
        config = load_perception_config(config)
    point = config.trunk_point
    if trunk_point:  # None or "" (a port cannot hold None): the config's method
        problems: list[Diagnostic] = []
        point = override(point, {"method": trunk_point}, Position(config.source), problems, "trunk_point")
        if problems:
            raise VinumError(problems)
    seg = make_segmenter(segmenter, config, **options)
    settings = getattr(seg, "config", None)
    labels = (settings.label,) if isinstance(settings, MaskRCNNConfig) else ()
    return TrunkDetector(seg, point, labels=labels, source=segmenter)
