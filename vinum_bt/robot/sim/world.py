"""The pybullet world: a scenario's layout built as bodies in a DIRECT (headless) client.

Everything is kinematic: bodies have visual shapes only and the simulator never steps
pybullet's physics. The world exists to be rendered by the camera
(:mod:`vinum_bt.robot.sim.camera`) with pybullet's CPU renderer, and to say, through
:attr:`World.labels`, which object every segmentation-buffer id belongs to.

The robot's body is either a proxy box of the profile's size (HyQReal) or a URDF from
``pybullet_data`` (``aliengo/aliengo.urdf``); :meth:`World.place_robot` moves it to the
robot's true pose before a frame is rendered.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vinum_bt.robot.sim.quiet import c_output_quiet

with c_output_quiet():
    import pybullet  # prints its build time from C
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from vinum_bt.errors import Position, VinumError
from vinum_bt.robot.profile import BodySpec
from vinum_bt.robot.sim.labels import encode
from vinum_bt.robot.sim.layout import Layout, Placed
from vinum_bt.robot.sim.scenario import Colour, Scenario
from vinum_bt.types import Pose2D

__all__ = ["World", "Label"]


@dataclass(frozen=True)
class Label:
    """What a pybullet body is: ``kind`` (vine, ball, post, stake, wire, ground, robot) and its id."""

    kind: str
    id: int = -1


def _rgba(colour: Colour | tuple[float, float, float], scale: float = 255.0) -> list[float]:
    return [c / scale for c in colour] + [1.0]


class World:
    """One headless pybullet client holding the vineyard and the robot's body."""

    def __init__(self, scenario: Scenario, layout: Layout, body: BodySpec) -> None:
        self.scenario = scenario
        self.layout = layout
        self.body_spec = body
        with c_output_quiet():  # pybullet prints argv[0]= on connect
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.labels: dict[int, Label] = {}
        self._build()
        self.robot_uid = self._build_robot(body)
        self.labels[self.robot_uid] = Label("robot")

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if getattr(self, "client", None) is not None:
            try:
                self.client.disconnect()
            except pybullet.error:
                pass
            self.client = None

    def _body(self, shape: int, xyz: tuple[float, float, float], quat: tuple[float, float, float, float] = (0, 0, 0, 1)) -> int:
        return self.client.createMultiBody(baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=shape, basePosition=list(xyz), baseOrientation=list(quat))

    def _cylinder(self, obj: Placed) -> int:
        shape = self.client.createVisualShape(pybullet.GEOM_CYLINDER, radius=obj.radius, length=obj.height, rgbaColor=_rgba(obj.colour))
        return self._body(shape, (obj.x, obj.y, obj.z))

    def _build(self) -> None:
        sc = self.scenario
        pts = [p for line in self.layout.rows for p in line]
        cx, cy = np.mean(pts, axis=0) if pts else (0.0, 0.0)
        ground = self.client.createVisualShape(pybullet.GEOM_BOX, halfExtents=[40, 40, 0.01], rgbaColor=_rgba(sc.ground_colour))
        self.labels[self._body(ground, (float(cx), float(cy), -0.01))] = Label("ground")
        for obj in self.layout.targets:
            if obj.kind == "ball":
                shape = self.client.createVisualShape(pybullet.GEOM_SPHERE, radius=obj.radius, rgbaColor=_rgba(obj.colour))
                uid = self._body(shape, (obj.x, obj.y, obj.z))
            else:
                uid = self._cylinder(obj)
            self.labels[uid] = Label(obj.kind, obj.id)
        for obj in self.layout.posts:
            half = obj.radius
            shape = self.client.createVisualShape(pybullet.GEOM_BOX, halfExtents=[half, half, obj.height / 2], rgbaColor=_rgba(obj.colour))
            yaw = math.atan2(obj.tangent[1], obj.tangent[0])
            self.labels[self._body(shape, (obj.x, obj.y, obj.z), self.client.getQuaternionFromEuler([0, 0, yaw]))] = Label("post", obj.id)
        for obj in self.layout.stakes:
            self.labels[self._cylinder(obj)] = Label("stake", obj.id)
        if sc.wire.enabled and sc.targets == "trunk":
            for line in self.layout.rows:
                self._wire(line)

    def _wire(self, line: np.ndarray) -> None:
        w = self.scenario.wire
        knots = line[:: max(1, len(line) // 12)]
        if not np.allclose(knots[-1], line[-1]):
            knots = np.vstack([knots, line[-1]])
        for a, b in zip(knots[:-1], knots[1:]):
            seg = b - a
            length = float(np.hypot(*seg))
            if length < 1e-6:
                continue
            yaw = math.atan2(seg[1], seg[0])
            quat = self.client.getQuaternionFromEuler([0.0, math.pi / 2, yaw])
            shape = self.client.createVisualShape(pybullet.GEOM_CYLINDER, radius=w.diameter / 2, length=length, rgbaColor=_rgba(w.colour))
            mid = (a + b) / 2
            self.labels[self._body(shape, (float(mid[0]), float(mid[1]), w.height), quat)] = Label("wire")

    def _build_robot(self, body: BodySpec) -> int:
        if body.kind == "urdf":
            path = Path(pybullet_data.getDataPath()) / body.urdf
            if not path.is_file() and not Path(body.urdf).is_file():
                raise VinumError(f"robot body URDF not found: {body.urdf}", where=Position(body.urdf), hint="use a path relative to pybullet_data, e.g. aliengo/aliengo.urdf")
            return self.client.loadURDF(str(path if path.is_file() else body.urdf), [0, 0, body.base_height], useFixedBase=True)
        half = [s / 2 for s in body.size]
        shape = self.client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=_rgba(body.colour, 1.0))
        return self._body(shape, (0.0, 0.0, body.base_height))

    def place_robot(self, pose: Pose2D) -> None:
        """Move the robot's body to ``pose`` (the truth) before rendering."""
        quat = self.client.getQuaternionFromEuler([0.0, 0.0, pose.yaw])
        self.client.resetBasePositionAndOrientation(self.robot_uid, [pose.x, pose.y, self.body_spec.base_height], quat)

    def label_lut(self) -> np.ndarray:
        """A table from pybullet body id to the :mod:`~vinum_bt.robot.sim.labels` encoding."""
        lut = np.zeros(max(self.labels) + 1, np.int32)
        for body, label in self.labels.items():
            lut[body] = encode(label.kind, label.id)
        return lut
