"""The simulated RGB-D camera: pybullet's CPU renderer plus the faults of a real sensor.

:class:`SimCamera` renders colour, depth and segmentation from the camera's *true*
pose (the camera sees the real scene) and stamps the frame with the pose the robot
*believes* it has (what a real robot's tf tree gives), so a re-detection reveals the
base's drift. The pipeline, in order:

1. render with ``ER_TINY_RENDERER`` through a projection built from the intrinsics K,
   lit by :attr:`SimCamera.lighting`; then :attr:`SimCamera.shade`, when set, repaints
   the clean colour from the segmentation (the dataset randomiser's bark and ground
   texture);
2. depth from the z-buffer: ``z = far * near / (far - (far - near) * zbuf)``, which is
   the distance along the optical axis, as an aligned depth image holds;
3. fog: colour fades towards the fog colour by ``f = 1 - exp(-density * z)``, and
   each pixel loses its depth with probability ``dropout * f``;
4. low light: colour scaled by ``light`` with sensor noise growing as light falls;
5. depth noise ``N(0, (noise_at_1m * z**2)**2)``, half of its variance correlated
   over 16-pixel blocks (stereo matching windows), half per pixel; random dropouts;
6. the range limits: depth outside ``[depth_min, depth_max]`` becomes NaN.

With ``noise=False`` steps 3-5 keep only their deterministic parts (fog contrast,
light scaling), so rendered depth equals the geometry.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from vinum_bt.robot.sim.quiet import c_output_quiet

with c_output_quiet():
    import pybullet  # prints its build time from C

from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.profile import CameraSpec
from vinum_bt.robot.sim.scenario import Scenario
from vinum_bt.robot.sim.world import World
from vinum_bt.types import Pose2D

__all__ = ["SimCamera", "Lighting", "camera_pose", "intrinsics"]

# Columns: the optical frame's x (right), y (down), z (forward) in the camera body frame
# (x forward, y left, z up).
_R_BODY_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_GL_FROM_OPTICAL = np.diag([1.0, -1.0, -1.0, 1.0])
_NEAR = 0.05


@dataclass(frozen=True)
class Lighting:
    """pybullet's renderer lighting: direction towards the light (map frame), ambient,
    diffuse and specular coefficients, and whether bodies cast shadows."""

    direction: tuple[float, float, float] = (0.4, -0.3, 1.0)
    ambient: float = 0.6
    diffuse: float = 0.45
    specular: float = 0.0
    shadow: bool = False


def _rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def intrinsics(spec: CameraSpec) -> np.ndarray:
    """The 3x3 camera matrix K of ``spec``."""
    return np.array([[spec.fx, 0.0, spec.cx], [0.0, spec.fy, spec.cy], [0.0, 0.0, 1.0]])


def camera_pose(base: Pose2D, spec: CameraSpec, base_height: float) -> np.ndarray:
    """``T_map_camera`` (4x4, optical frame) for the base standing at ``base``."""
    t_map_base = np.eye(4)
    t_map_base[:3, :3] = _rotation_rpy(0.0, 0.0, base.yaw)
    t_map_base[:3, 3] = (base.x, base.y, base_height)
    t_base_cam = np.eye(4)
    t_base_cam[:3, :3] = _rotation_rpy(*spec.mount_rpy) @ _R_BODY_OPTICAL
    t_base_cam[:3, 3] = spec.mount_xyz
    return t_map_base @ t_base_cam


def _projection(spec: CameraSpec, far: float) -> list[float]:
    w, h, n = spec.width, spec.height, _NEAR
    p = np.array(
        [
            [2 * spec.fx / w, 0.0, 1 - 2 * spec.cx / w, 0.0],
            [0.0, 2 * spec.fy / h, 2 * spec.cy / h - 1, 0.0],
            [0.0, 0.0, -(far + n) / (far - n), -2 * far * n / (far - n)],
            [0.0, 0.0, -1.0, 0.0],
        ]
    )
    return list(p.T.flatten())


class SimCamera:
    """Renders :class:`RGBDFrame` objects of ``world`` through the camera ``spec``."""

    def __init__(self, world: World, spec: CameraSpec, scenario: Scenario, rng: np.random.Generator, *, noise: bool = True) -> None:
        self.world = world
        self.spec = spec
        self.scenario = scenario
        self.rng = rng
        self.noise = noise
        self.K = intrinsics(spec)
        self.far = spec.depth_max * 1.5 + 1.0
        self._proj = _projection(spec, self.far)
        self._lut = world.label_lut()
        self.renders = 0
        self.lighting = Lighting()
        self.shade: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def render(self, t_map_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Clean ``(rgb, depth, segmentation)`` seen from ``t_map_camera``; depth is inf on the sky."""
        view = np.linalg.inv(t_map_camera @ _GL_FROM_OPTICAL)
        w, h = self.spec.width, self.spec.height
        _, _, rgba, zbuf, seg = self.world.client.getCameraImage(
            w,
            h,
            viewMatrix=list(view.T.flatten()),
            projectionMatrix=self._proj,
            renderer=pybullet.ER_TINY_RENDERER,
            lightDirection=list(self.lighting.direction),
            lightAmbientCoeff=self.lighting.ambient,
            lightDiffuseCoeff=self.lighting.diffuse,
            lightSpecularCoeff=self.lighting.specular,
            shadow=int(self.lighting.shadow),
        )
        self.renders += 1
        rgb = np.asarray(rgba, np.uint8).reshape(h, w, 4)[:, :, :3].copy()
        zbuf = np.asarray(zbuf, np.float32).reshape(h, w)
        seg_raw = np.asarray(seg, np.int64).reshape(h, w)
        sky = seg_raw < 0
        depth = (self.far * _NEAR / (self.far - (self.far - _NEAR) * zbuf)).astype(np.float32)
        depth[sky] = np.inf
        rgb[sky] = self.scenario.sky_colour
        uid = np.where(sky, 0, seg_raw & ((1 << 24) - 1))
        segmentation = np.where(sky, 0, self._lut[np.clip(uid, 0, len(self._lut) - 1)]).astype(np.int32)
        return rgb, depth, segmentation

    def _faults(self, rgb: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        spec, sc, rng = self.spec, self.scenario, self.rng
        h, w = depth.shape
        z = np.where(np.isfinite(depth), depth, self.far)
        colour: np.ndarray = rgb.astype(np.float32)
        invalid = ~np.isfinite(depth)
        if sc.fog.density > 0:
            f = (1.0 - np.exp(-sc.fog.density * z))[..., None]
            colour = colour * (1.0 - f) + np.asarray(sc.fog.colour, np.float32) * f
            if self.noise and sc.fog.dropout > 0:
                invalid |= rng.random((h, w)) < sc.fog.dropout * f[..., 0]
        if sc.light != 1.0:
            colour *= sc.light
        if self.noise:
            colour += rng.normal(0.0, 2.0 / min(sc.light, 1.0), colour.shape)
            sigma = spec.noise_at_1m * z * z
            coarse: np.ndarray = rng.normal(0.0, 1.0, (max(1, h // 16), max(1, w // 16))).astype(np.float32)
            coarse = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_NEAREST)
            fine = rng.normal(0.0, 1.0, (h, w)).astype(np.float32)
            depth = depth + sigma * (coarse + fine) * np.float32(math.sqrt(0.5))
            if spec.dropout > 0:
                invalid |= rng.random((h, w)) < spec.dropout
        depth = depth.astype(np.float32)
        invalid |= (depth < spec.depth_min) | (depth > spec.depth_max)
        depth[invalid] = np.nan
        return np.clip(colour, 0, 255).astype(np.uint8), depth

    def capture(self, true_pose: Pose2D, believed_pose: Pose2D, stamp: float) -> RGBDFrame:
        """A frame rendered from the true pose, stamped with the believed camera pose."""
        height = self.world.body_spec.base_height
        self.world.place_robot(true_pose)
        rgb, depth, seg = self.render(camera_pose(true_pose, self.spec, height))
        if self.shade is not None:
            rgb = self.shade(rgb, seg)
        rgb, depth = self._faults(rgb, depth)
        return RGBDFrame(
            stamp=stamp,
            rgb=rgb,
            depth=depth,
            K=self.K.copy(),
            T_map_camera=camera_pose(believed_pose, self.spec, height),
            distortion=np.asarray(self.spec.distortion, float),
            frame_id="camera_color_optical_frame",
            segmentation=seg,
        )
