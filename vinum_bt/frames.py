"""Camera frames: one synchronised colour + depth image with its calibration and pose.

Frames: ``RGBDFrame.T_map_camera`` maps points from the camera optical frame (REP-103:
z forward, x right, y down) to ``map``. Depth is float32 metres with NaN where
invalid; adapters convert (D435 16UC1 millimetres, ZED 32FC1 metres).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["RGBDFrame"]


@dataclass(frozen=True)
class RGBDFrame:
    """One synchronised colour + aligned depth frame with its calibration and pose.

    ``rgb`` is HxWx3 uint8 (RGB order), ``depth`` HxW float32 metres (NaN invalid),
    ``K`` the 3x3 intrinsics, ``distortion`` the plumb-bob coefficients (k1 k2 p1 p2 k3),
    ``T_map_camera`` the 4x4 pose of the camera optical frame in ``map`` at ``stamp``.
    ``segmentation`` is optional ground truth (simulator only; never used by perception
    at run time, only by dataset export and tests).
    """

    stamp: float
    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_map_camera: np.ndarray
    distortion: np.ndarray = field(default_factory=lambda: np.zeros(5))
    frame_id: str = "camera_color_optical_frame"
    segmentation: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of the images."""
        return (int(self.depth.shape[0]), int(self.depth.shape[1]))
