"""Is the camera still there? The check that stops a row instead of ending it falsely.

Without frames (a dead driver, a cut cable) or without depth (every pixel NaN: a
lens covered in fog or mud) the detection leaves see no trunks; the mission would
walk the vines it already knows and then, finding nothing ahead, declare the row
complete. ``CameraHealthy`` is placed before that conclusion: it looks at the
robot's newest frame once and FAILS, with a ``fault`` event (``stage: camera``) and a
message naming the problem, when there is no frame, when the newest frame is older
than ``max_age`` mission seconds, or when fewer than ``min_valid_depth`` of its depth
pixels are valid. A transient drop-out that has recovered by then passes.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.events import Fault
from vinum_bt.validate import MAX_SECONDS, Range

__all__ = ["CameraHealthy"]


class CameraHealthy(MissionLeaf):
    """SUCCESS while the camera delivers fresh frames with depth; FAILURE (and a fault) otherwise."""

    INPUT_PORTS = {
        "max_age": PortInformation(float, description="mission seconds the newest frame may be old", default_value=5.0),
        "min_valid_depth": PortInformation(float, description="fraction of depth pixels that must be valid (finite)", default_value=0.01),
    }
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    PORT_RANGES = {"max_age": Range(0.0, MAX_SECONDS, positive=True), "min_valid_depth": Range(0.0, 1.0)}

    def _problem(self) -> str:
        frame = self.context.robot.frame()
        if frame is None:
            return "camera: no frame has arrived"
        age = self.context.now() - frame.stamp
        if age > float(self.get_input("max_age")):
            return f"camera: the newest frame is {age:.1f} s old (frames stopped)"
        valid = float(np.isfinite(frame.depth).mean()) if frame.depth.size else 0.0
        if valid < float(self.get_input("min_valid_depth")):
            return f"camera: only {100 * valid:.1f}% of depth pixels are valid (depth lost)"
        return ""

    def update(self) -> Status:
        problem = self._problem()
        if problem:
            self.emit(Fault(stage="camera", reason=f"{problem}; cannot tell whether the row is done, stopping"))
            self.feedback_message = problem
            return Status.FAILURE
        self.feedback_message = "camera ok"
        return Status.SUCCESS
