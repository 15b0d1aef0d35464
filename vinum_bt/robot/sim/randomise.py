"""Domain randomisation of the simulated vineyard for detector training data.

A detector trained on one scenario's bark brown, one trunk size and one sky learns
those; the paper's Mask R-CNN must find trunks on bark it was not shown, in fog and
at dusk. :class:`Randomiser` varies every factor a row view has, in two stages:

per world (a fresh pybullet world every few images, :meth:`Randomiser.scenario`)
    vine spacing (rows 6-10 m long) and position jitter, trunk thickness and height (the cordon wire at
    the trunk top), posts (spacing, height, colour), clutter stakes (count, distance
    from the row, thickness, height), ground and sky colour, fog density and colour,
    and the overall light level;
per image (:meth:`Randomiser.dress`)
    each trunk's bark shade (the natural range from brown to weathered grey, and how
    bright), lean (tilted about its foot), each stake's wood shade, bark and ground
    texture (multiplicative noise, vertical streaks on wood), the sun (direction,
    ambient and diffuse strength, cast shadows or not), and the camera's height and
    pitch on its mount.

Every factor is drawn from the training ranges (:data:`TRAIN`), except in a held-out
*condition* (:data:`CONDITIONS`), where one factor is moved outside them: bark shades
from the gap of the training palette (``unseen_bark``), dense clutter, thick fog, low
light, close vine spacing. What was drawn is returned with each image (COCO
``images[].vinum``), so tests and analyses can check it against the pixels.

Pure numpy and OpenCV on the world's pybullet client; :mod:`vinum_bt.robot.sim.dataset`
drives it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from vinum_bt.robot.sim.camera import Lighting
from vinum_bt.robot.sim.labels import KINDS, decode
from vinum_bt.robot.sim.scenario import ClutterSpec, FogSpec, PostSpec, Scenario

__all__ = ["Ranges", "TRAIN", "CONDITIONS", "Randomiser", "bark_shade"]

_BROWN = np.array([110.0, 75.0, 40.0])  # the simulator's bark
_GREY = np.array([132.0, 128.0, 120.0])  # weathered grey bark


def bark_shade(greyness: float, brightness: float) -> tuple[int, int, int]:
    """The bark colour ``greyness`` of the way from brown to grey, scaled by ``brightness``."""
    colour = ((1.0 - greyness) * _BROWN + greyness * _GREY) * brightness
    return tuple(int(v) for v in np.clip(np.round(colour), 0, 255))  # type: ignore[return-value]


@dataclass(frozen=True)
class Ranges:
    """The interval of every randomised factor (uniform draws unless said otherwise).

    ``greyness`` is a list of intervals (the training palette leaves a gap for the
    ``unseen_bark`` condition); ``fog_probability`` is the share of worlds with fog at
    all; ``clutter`` counts stakes per row; ``lean_deg`` is the largest trunk tilt.
    """

    greyness: tuple[tuple[float, float], ...] = ((0.0, 0.4), (0.65, 1.0))
    brightness: tuple[float, float] = (0.6, 1.3)
    diameter: tuple[float, float] = (0.05, 0.14)
    trunk_height: tuple[float, float] = (0.8, 1.2)
    lean_deg: float = 8.0
    vine_spacing: tuple[float, float] = (0.7, 1.3)
    jitter: tuple[float, float] = (0.0, 0.05)
    clutter: tuple[int, int] = (0, 5)
    light: tuple[float, float] = (0.55, 1.3)
    fog_probability: float = 0.4
    fog_density: tuple[float, float] = (0.02, 0.12)
    texture: tuple[float, float] = (0.0, 0.3)
    camera_dz: tuple[float, float] = (-0.15, 0.15)
    camera_dpitch: tuple[float, float] = (-0.12, 0.2)


TRAIN = Ranges()
"""The training distribution."""

CONDITIONS: dict[str, Ranges] = {
    "unseen_bark": dataclasses.replace(TRAIN, greyness=((0.42, 0.63),)),
    "dense_clutter": dataclasses.replace(TRAIN, clutter=(14, 24)),
    "fog": dataclasses.replace(TRAIN, fog_probability=1.0, fog_density=(0.25, 0.5)),
    "low_light": dataclasses.replace(TRAIN, light=(0.25, 0.42)),
    "close_spacing": dataclasses.replace(TRAIN, vine_spacing=(0.4, 0.55)),
}
"""The held-out conditions: each moves one factor outside :data:`TRAIN`."""


def _uniform(rng: np.random.Generator, interval: tuple[float, float]) -> float:
    return float(rng.uniform(*interval))


def _colour(rng: np.random.Generator, low: tuple[int, int, int], high: tuple[int, int, int]) -> tuple[int, int, int]:
    t = rng.random()
    return tuple(int(a + t * (b - a) + rng.integers(-10, 11)) for a, b in zip(low, high))  # type: ignore[return-value]


def _noise(rng: np.random.Generator, h: int, w: int, cell: tuple[int, int]) -> np.ndarray:
    """Smooth zero-mean unit noise, blobs of about ``cell`` = (rows, cols) pixels."""
    coarse = rng.normal(0.0, 1.0, (max(2, h // cell[0]), max(2, w // cell[1]))).astype(np.float32)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)


class Randomiser:
    """Draws randomised worlds and dresses each image of them, from ``ranges``."""

    def __init__(self, ranges: Ranges, rng: np.random.Generator) -> None:
        self.ranges = ranges
        self.rng = rng
        self._feet: dict[int, tuple[float, float, float]] = {}  # trunk body -> upright centre

    def greyness(self) -> float:
        """A greyness from the palette's intervals (each picked by its width)."""
        intervals = self.ranges.greyness
        widths = np.array([b - a for a, b in intervals])
        a, b = intervals[int(self.rng.choice(len(intervals), p=widths / widths.sum()))]
        return float(self.rng.uniform(a, b))

    def scenario(self, base: Scenario) -> tuple[Scenario, dict[str, Any]]:
        """A randomised copy of ``base`` for one world, and what was drawn."""
        r, rng = self.ranges, self.rng
        height = _uniform(rng, r.trunk_height)
        spacing = _uniform(rng, r.vine_spacing)
        fog = rng.random() < r.fog_probability
        drawn: dict[str, Any] = {
            "vine_spacing": spacing,
            "diameter": _uniform(rng, r.diameter),
            "trunk_height": height,
            "clutter": int(rng.integers(r.clutter[0], r.clutter[1] + 1)),
            "light": _uniform(rng, r.light),
            "fog_density": _uniform(rng, r.fog_density) if fog else 0.0,
        }
        vines = int(round(rng.uniform(6.0, 10.0) / spacing)) + 1  # rows 6-10 m long
        rows = dataclasses.replace(base.rows, vines=vines, vine_spacing=spacing, jitter=_uniform(rng, r.jitter), missing=(), missing_probability=0.05)
        trunk = dataclasses.replace(base.trunk, diameter=drawn["diameter"], height=height)
        posts = (
            PostSpec(every=int(rng.integers(3, 7)), height=float(rng.uniform(1.2, 1.9)), width=float(rng.uniform(0.05, 0.1)), colour=_colour(rng, (95, 95, 95), (175, 175, 170)))
            if rng.random() < 0.8
            else None
        )
        clutter = ClutterSpec(
            count=drawn["clutter"], offset=(0.3, 1.3), diameter=float(rng.uniform(0.025, 0.07)), height=float(rng.uniform(0.5, 1.1)), colour=bark_shade(self.greyness(), 1.0)
        )
        fog_spec = FogSpec(density=drawn["fog_density"], colour=_colour(rng, (175, 175, 180), (225, 225, 230)), dropout=float(rng.uniform(0.2, 0.9)))
        ground = _colour(rng, (70, 85, 45), (125, 105, 80))  # grass green to bare soil
        sky = _colour(rng, (140, 180, 225), (215, 215, 220))  # blue to overcast
        wire = dataclasses.replace(base.wire, height=max(0.3, height - 0.08), enabled=rng.random() < 0.85)
        scenario = dataclasses.replace(
            base, rows=rows, trunk=trunk, posts=posts, clutter=clutter, fog=fog_spec, light=drawn["light"], ground_colour=ground, sky_colour=sky, wire=wire
        )
        return scenario, drawn

    def dress(self, robot: Any) -> dict[str, Any]:
        """Re-shade, tilt and light ``robot``'s world and move its camera for the next image."""
        r, rng = self.ranges, self.rng
        world, camera = robot.world, robot.camera
        client = world.client
        shades = []
        for uid, label in world.labels.items():
            if label.kind == "vine":
                greyness, brightness = self.greyness(), _uniform(rng, r.brightness)
                shades.append((greyness, brightness))
                client.changeVisualShape(uid, -1, rgbaColor=[c / 255.0 for c in bark_shade(greyness, brightness)] + [1.0])
                self._lean(client, uid)
            elif label.kind == "stake":
                client.changeVisualShape(uid, -1, rgbaColor=[c / 255.0 for c in bark_shade(self.greyness(), _uniform(rng, r.brightness))] + [1.0])
        azimuth, elevation = rng.uniform(0, 2 * math.pi), rng.uniform(0.35, 1.4)
        camera.lighting = Lighting(
            direction=(math.cos(azimuth) * math.cos(elevation), math.sin(azimuth) * math.cos(elevation), math.sin(elevation)),
            ambient=float(rng.uniform(0.35, 0.75)),
            diffuse=float(rng.uniform(0.3, 0.7)),
            shadow=bool(rng.random() < 0.5),
        )
        spec = robot.profile.camera
        dz, dpitch = _uniform(rng, r.camera_dz), _uniform(rng, r.camera_dpitch)
        x, y, z = spec.mount_xyz
        roll, pitch, yaw = spec.mount_rpy
        camera.spec = dataclasses.replace(spec, mount_xyz=(x, y, z + dz), mount_rpy=(roll, pitch + dpitch, yaw))
        texture = _uniform(rng, r.texture)
        seed = int(rng.integers(0, 2**31))
        camera.shade = lambda rgb, seg: _texture(rgb, seg, texture, np.random.default_rng(seed))
        return {
            "bark": [[round(g, 3), round(b, 3)] for g, b in shades],
            "texture": texture,
            "camera_dz": dz,
            "camera_dpitch": dpitch,
            "shadow": camera.lighting.shadow,
            "sun": [round(v, 3) for v in camera.lighting.direction],
        }

    def _lean(self, client: Any, uid: int) -> None:
        """Tilt a trunk by up to ``lean_deg`` about its foot, in a random direction."""
        if uid not in self._feet:  # the upright centre, before any tilt of this world
            self._feet[uid] = client.getBasePositionAndOrientation(uid)[0]
        fx, fy, half = self._feet[uid]
        tilt = math.radians(self.rng.uniform(0.0, self.ranges.lean_deg))
        toward = self.rng.uniform(0.0, 2 * math.pi)
        axis = (-math.sin(toward), math.cos(toward), 0.0)
        quat = client.getQuaternionFromAxisAngle(axis, tilt)
        centre = (fx + half * math.sin(tilt) * math.cos(toward), fy + half * math.sin(tilt) * math.sin(toward), half * math.cos(tilt))
        client.resetBasePositionAndOrientation(uid, centre, quat)

    def new_world(self) -> None:
        """Forget the trunk feet of the previous world (body ids are reused)."""
        self._feet.clear()


_WOOD = (KINDS.index("vine"), KINDS.index("stake"), KINDS.index("post"))
_GROUND = KINDS.index("ground")


def _texture(rgb: np.ndarray, seg: np.ndarray, amount: float, rng: np.random.Generator) -> np.ndarray:
    """Bark streaks on wood, blotches on the ground: multiplicative noise of strength ``amount``."""
    if amount <= 0:
        return rgb
    h, w = seg.shape
    kinds, _ = decode(seg)
    gain = np.ones((h, w), np.float32)
    wood = np.isin(kinds, _WOOD)
    ground = kinds == _GROUND
    gain[wood] += amount * _noise(rng, h, w, (24, 2))[wood]
    gain[ground] += amount * _noise(rng, h, w, (6, 10))[ground]
    return np.clip(rgb.astype(np.float32) * gain[..., None], 0, 255).astype(np.uint8)
