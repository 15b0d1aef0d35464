"""Injected faults: what goes wrong in a real vineyard, on cue, around the simulated robot.

:class:`FaultyRobot` wraps a robot port and makes scripted things go wrong at given
simulated times, so a test (or a scenario's ``faults:`` list) can check that the tree
copes: it retries, re-detects, skips a vine with a reason, or stops with a clear
fault, and never loses or repeats a vine. Each :class:`Fault` has a ``kind``:

``camera_stop``
    from ``at`` for ``duration`` seconds (for good when left out) no new frame
    arrives: ``frame()`` keeps returning the last one, growing old, as a topic whose
    driver died does.
``depth_nan``
    frames arrive but every depth pixel is NaN (a covered lens, a stereo failure).
``fog``
    a fog patch: while the robot's believed position is inside ``region``
    ``[xmin, ymin, xmax, ymax]`` (map metres) -- or, without a region, during the time
    window -- the camera renders the scenario's fog model with ``density`` and
    ``dropout`` (:mod:`vinum_bt.robot.sim.camera`).
``goal_abort``
    the next ``count`` goals sent after ``at`` are aborted by the navigation stack.
``stuck``
    from ``at`` for ``duration`` seconds the base makes no progress: a running goal
    stops moving and new goals stay ACTIVE without moving (mud, a trapped foot).
``prune_fail``
    the next ``count`` pruning cycles started after ``at`` fail.
``clock_jump``
    at ``at`` the robot's clock jumps by ``jump`` seconds (forward or back), and frame
    stamps with it.

In a scenario file::

    faults:
      - {kind: camera_stop, at: 40.0}              # camera gone for good at t = 40 s
      - {kind: goal_abort, at: 0.0, count: 2}
      - {kind: fog, region: [1.0, -2.0, 2.5, 1.0], density: 3.0, dropout: 1.0}

:func:`read_faults` validates such a list with positioned messages; ``make_sim_robot``
wraps the simulator when the scenario has faults. Everything not faulted is passed
through, so the wrapper is still the robot port (and ``Steppable``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vinum_bt.errors import Diagnostic
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import ClosesOnExit, PruneRequest
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D
from vinum_bt.validate import MAX_EXTENT, MAX_SECONDS, SectionReader
from vinum_bt.yamlpos import PosDict, PosList

__all__ = ["Fault", "FaultyRobot", "FAULT_KINDS", "read_faults"]

FAULT_KINDS = ("camera_stop", "depth_nan", "fog", "goal_abort", "stuck", "prune_fail", "clock_jump")
_COUNTED = ("goal_abort", "prune_fail")


@dataclass(frozen=True)
class Fault:
    """One scripted fault (see the module docstring for what each kind does)."""

    kind: str
    at: float = 0.0
    duration: float = math.inf
    count: int = 1
    jump: float = 0.0
    region: tuple[float, float, float, float] | None = None
    density: float = 2.0
    dropout: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"unknown fault kind '{self.kind}' (use one of {', '.join(FAULT_KINDS)})")

    def active(self, t: float) -> bool:
        """True while a windowed fault is on at simulated time ``t``."""
        return self.at <= t < self.at + self.duration


class _FaultClock:
    """The inner clock plus every clock jump that has happened."""

    def __init__(self, inner: Any, jumps: list[Fault]) -> None:
        self.inner = inner
        self.jumps = jumps

    def offset(self) -> float:
        t = self.inner.now()
        return sum(f.jump for f in self.jumps if t >= f.at)

    def now(self) -> float:
        return self.inner.now() + self.offset()


class FaultyRobot(ClosesOnExit):
    """A robot port that passes everything through to ``robot`` except the scripted faults.

    ``log`` lists ``(sim time, kind, detail)`` for every fault that struck, for tests.
    """

    def __init__(self, robot: Any, faults: list[Fault] | tuple[Fault, ...]) -> None:
        self.robot = robot
        self.faults = list(faults)
        self.profile = robot.profile
        self.clock = _FaultClock(robot.clock, [f for f in self.faults if f.kind == "clock_jump"])
        self.log: list[tuple[float, str, str]] = []
        self._left = {id(f): f.count for f in self.faults if f.kind in _COUNTED}
        self._last_frame: RGBDFrame | None = None
        self._camera = getattr(robot, "camera", None)
        self._clear_scenario = getattr(self._camera, "scenario", None)
        self._stuck_tasks: list[ManualTask] = []
        self._was_stuck = False
        self._noted: set[int] = set()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    # -- helpers ------------------------------------------------------------------------

    def _t(self) -> float:
        return self.robot.clock.now()

    def _on(self, kind: str) -> Fault | None:
        t = self._t()
        return next((f for f in self.faults if f.kind == kind and f.active(t)), None)

    def _take(self, kind: str) -> Fault | None:
        t = self._t()
        for f in self.faults:
            if f.kind == kind and t >= f.at and self._left[id(f)] > 0:
                self._left[id(f)] -= 1
                return f
        return None

    def _note(self, kind: str, detail: str) -> None:
        self.log.append((self._t(), kind, detail))

    def _note_once(self, fault: Fault, detail: str) -> None:
        if id(fault) not in self._noted:
            self._noted.add(id(fault))
            self._note(fault.kind, detail)

    def _in_fog(self) -> Fault | None:
        pose = self.robot.base_pose()
        for f in self.faults:
            if f.kind != "fog":
                continue
            if f.region is None:
                if f.active(self._t()):
                    return f
            elif f.region[0] <= pose.x <= f.region[2] and f.region[1] <= pose.y <= f.region[3]:
                return f
        return None

    # -- the port -----------------------------------------------------------------------

    def frame(self) -> RGBDFrame | None:
        stop = self._on("camera_stop")
        if stop is not None:
            self._note_once(stop, "frames stopped")
            return self._last_frame
        if self._camera is not None and self._clear_scenario is not None:
            fog = self._in_fog()
            spec = dataclasses.replace(self._clear_scenario.fog, density=fog.density, dropout=fog.dropout) if fog else self._clear_scenario.fog
            if self._camera.scenario.fog != spec:
                self._camera.scenario = dataclasses.replace(self._clear_scenario, fog=spec)
                self._note("fog", "entered a fog patch" if fog else "left the fog")
        frame = self.robot.frame()
        if frame is None:
            return None
        changes: dict[str, Any] = {}
        offset = self.clock.offset()
        if offset:
            changes["stamp"] = frame.stamp + offset
        nan = self._on("depth_nan")
        if nan is not None:
            self._note_once(nan, "every depth pixel NaN")
            changes["depth"] = np.full_like(frame.depth, np.nan)
        if changes:
            frame = dataclasses.replace(frame, **changes)
        self._last_frame = frame
        return frame

    def base_pose(self) -> Pose2D:
        return self.robot.base_pose()

    def navigate(self, goal: Pose2D) -> Any:
        if self._take("goal_abort") is not None:
            self._note("goal_abort", f"goal ({goal.x:.2f}, {goal.y:.2f}) aborted")
            task = ManualTask()
            task.finish(TaskStatus.FAILED, code=4, message="goal aborted by the navigation stack (injected fault)")
            return task
        if self._on("stuck") is not None:
            self._note("stuck", f"goal ({goal.x:.2f}, {goal.y:.2f}) accepted, no progress")
            task = ManualTask()
            task.set_active(distance_remaining=self.robot.base_pose().distance_to(goal))
            self._stuck_tasks.append(task)
            return task
        return self.robot.navigate(goal)

    def prune(self, vine: PruneRequest) -> Any:
        if self._take("prune_fail") is not None:
            self._note("prune_fail", f"pruning vine {vine.vine_id} failed")
            task = ManualTask()
            task.finish(TaskStatus.FAILED, code=1, message="the cut did not complete (injected fault)")
            return task
        return self.robot.prune(vine)

    def halt(self) -> None:
        for task in self._stuck_tasks:
            task.cancel()
        self.robot.halt()

    def close(self) -> None:
        self.robot.close()

    def advance(self, dt: float) -> None:
        stuck = self._on("stuck") is not None
        if stuck and not self._was_stuck:
            base = getattr(self.robot, "base", None)
            if base is not None:
                base.set_goal(None)  # the running goal stops moving; its task stays active
            self._note("stuck", "the base stopped making progress")
        self._was_stuck = stuck
        self.robot.advance(dt)
        for f in self.clock.jumps:
            if self._t() >= f.at:
                self._note_once(f, f"clock jumped by {f.jump:+g} s")


def read_faults(value: Any, problems: list[Diagnostic], where: Any) -> tuple[Fault, ...]:
    """Validate a scenario's ``faults:`` list; problems go to ``problems`` with positions."""
    if value is None:
        return ()
    if not isinstance(value, list):
        problems.append(Diagnostic(where, f"faults must be a list of mappings, got {value!r}", "e.g. faults: [{kind: camera_stop, at: 40.0}]"))
        return ()
    faults = []
    for i, item in enumerate(value):
        pos = value.pos_of(i) if isinstance(value, PosList) else where
        if not isinstance(item, PosDict):
            problems.append(Diagnostic(pos, f"faults[{i}] must be a mapping with a kind, got {item!r}", f"kinds: {', '.join(FAULT_KINDS)}"))
            continue
        r = SectionReader(item, f"faults[{i}]", problems, pos)
        kind = r.choice("kind", FAULT_KINDS)
        region = r.vector("region", 4, low=-MAX_EXTENT, high=MAX_EXTENT) if r.has("region") else None
        fault = dict(
            at=r.number("at", 0.0, low=0.0, high=MAX_SECONDS),
            duration=r.number("duration", math.inf, positive=True, high=MAX_SECONDS),
            count=r.integer("count", 1, low=1, high=1000),
            jump=r.number("jump", 0.0, low=-MAX_SECONDS, high=MAX_SECONDS),
            density=r.number("density", 2.0, low=0.0, high=10.0),
            dropout=r.number("dropout", 1.0, low=0.0, high=1.0),
        )
        r.check_unknown()
        if kind in FAULT_KINDS:
            faults.append(Fault(kind, region=tuple(region) if region else None, **fault))  # type: ignore[arg-type]
    return tuple(faults)
