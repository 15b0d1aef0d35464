"""The hold gate: the operator's pause and e-stop, applied once at the robot port.

Every run's robot is wrapped in a :class:`HoldGate` (the runner installs it, for every
adapter), the way :class:`~vinum_bt.robot.sim.faults.FaultyRobot` wraps the simulator.
Leaves therefore never implement holding: whatever a leaf does, it can only move the
robot through the gate, and the gate decides.

* **Hold** (a pause or an e-stop, from any channel: the terminal, the dashboard,
  ROS 2, a test): every running task is cancelled on the robot at once and no new
  motion starts. The leaves' tasks are not ended: they report ACTIVE with
  ``feedback()["held"] == True``, and a task a leaf starts while held waits the same
  way, unsent.
* **Release**: every held task is sent again (a pruning cycle starts from the
  beginning), so the tree carries on exactly where it was.
* **E-stop** also calls the robot's ``halt()`` at once, from the operator's thread.
* **The mission clock** (:attr:`HoldGate.clock`) stops while held, so every timeout a
  leaf counts on it pauses by itself and a hold never makes a goal time out.

Every call into the wrapped robot is serialised by one lock, so an e-stop arriving on
the dashboard's thread cannot interleave with a simulator step on the tick thread.
Attributes the port does not name (``advance``, ``score``, ``on_arrival``...) are
passed through, so the gate is still the adapter to everything above it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, Protocol

from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import Clock, PruneRequest, Robot
from vinum_bt.tasks import Task, TaskStatus
from vinum_bt.types import Pose2D

__all__ = ["HoldGate", "GatedTask", "MissionClock", "HoldSource"]


class HoldSource(Protocol):
    """What the gate listens to: the run's operator (:class:`vinum_bt.mission.operator.Operator`)."""

    @property
    def holding(self) -> bool: ...

    @property
    def estopped(self) -> bool: ...

    def listen(self, callback: Callable[[Any], None]) -> None: ...


class MissionClock:
    """The robot's clock with held time left out: it stands still while the gate holds."""

    def __init__(self, inner: Clock, lock: threading.RLock) -> None:
        self._inner = inner
        self._lock = lock
        self._held_total = 0.0
        self._held_since: float | None = None

    def now(self) -> float:
        """Robot seconds minus every second spent held (frozen during a hold)."""
        with self._lock:
            t = self._inner.now() if self._held_since is None else self._held_since
            return t - self._held_total

    def stop(self) -> None:
        """Freeze the mission clock (the gate starts holding)."""
        if self._held_since is None:
            self._held_since = self._inner.now()

    def start(self) -> None:
        """Let the mission clock run again (the gate releases)."""
        if self._held_since is not None:
            self._held_total += max(0.0, self._inner.now() - self._held_since)
            self._held_since = None


class GatedTask:
    """A leaf's handle on a robot task that the gate may hold and send again.

    ``send`` starts the task on the robot; while the gate holds there is no robot task
    and the handle reports ACTIVE with ``{"held": True}`` feedback.
    """

    def __init__(self, gate: HoldGate, kind: str, send: Callable[[], Task]) -> None:
        self.kind = kind
        self._gate = gate
        self._send = send
        self._inner: Task | None = None
        self._ended: tuple[TaskStatus, str] | None = None  # ended by the gate itself, never sent: (status, why)

    def status(self) -> TaskStatus:
        with self._gate._lock:
            if self._ended is not None:
                return self._ended[0]
            if self._inner is None:
                return TaskStatus.ACTIVE
            return self._inner.status()

    def feedback(self) -> dict[str, Any]:
        with self._gate._lock:
            if self._inner is None:
                return {"held": True}
            return self._inner.feedback()

    def result(self) -> dict[str, Any]:
        with self._gate._lock:
            if self._ended is not None:
                return {"code": 0, "message": self._ended[1]}
            return self._inner.result() if self._inner is not None else {}

    def cancel(self) -> None:
        with self._gate._lock:
            if self._ended is not None:
                return
            if self._inner is None:
                self._end("cancelled while held, never sent")
            elif not self._inner.status().done:
                self._inner.cancel()

    @property
    def live(self) -> bool:
        """True while the leaf still waits on this task (not ended, robot task not done)."""
        return self._ended is None and (self._inner is None or not self._inner.status().done)

    def _end(self, why: str) -> None:
        self._ended = (TaskStatus.CANCELLED, why)
        self._gate._forget(self)

    def _hold(self) -> None:
        if self._inner is not None and not self._inner.status().done:
            self._inner.cancel()
        self._inner = None

    def _start(self) -> None:
        self._inner = self._send()


class HoldGate:
    """Wrap ``robot`` so that ``operator``'s hold acts on every task, whoever started it."""

    def __init__(self, robot: Robot, operator: HoldSource) -> None:
        self.robot = robot
        self.operator = operator
        self.profile = robot.profile
        self._lock = threading.RLock()
        self.clock = MissionClock(robot.clock, self._lock)
        self._tasks: list[GatedTask] = []
        self._held = False
        operator.listen(self._on_operator)
        self._sync()

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name == "robot":
            raise AttributeError(name)
        return getattr(self.robot, name)

    # --- the port -----------------------------------------------------------------------

    def frame(self) -> RGBDFrame | None:
        with self._lock:
            return self.robot.frame()

    def base_pose(self) -> Pose2D:
        with self._lock:
            return self.robot.base_pose()

    def navigate(self, goal: Pose2D) -> Task:
        with self._lock:
            for task in self._tasks:
                if task.kind == "navigate" and task._inner is None:
                    task._end("pre-empted while held, never sent")
            return self._open("navigate", lambda: self.robot.navigate(goal))

    def prune(self, vine: PruneRequest) -> Task:
        with self._lock:
            return self._open("prune", lambda: self.robot.prune(vine))

    def halt(self) -> None:
        with self._lock:
            for task in list(self._tasks):
                task.cancel()
            self.robot.halt()

    def advance(self, dt: float) -> None:
        """Step a simulated robot (serialised with the operator's inputs)."""
        with self._lock:
            self.robot.advance(dt)  # type: ignore[attr-defined]

    def close(self) -> None:
        """Close the wrapped robot."""
        with self._lock:
            self.robot.close()

    def __enter__(self) -> HoldGate:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- holding ------------------------------------------------------------------------

    def _open(self, kind: str, send: Callable[[], Task]) -> GatedTask:
        self._tasks = [t for t in self._tasks if t.live]
        task = GatedTask(self, kind, send)
        self._tasks.append(task)
        if not self._held:
            task._start()
        return task

    def _forget(self, task: GatedTask) -> None:
        if task in self._tasks:
            self._tasks.remove(task)

    def _on_operator(self, _decision: Any) -> None:
        self._sync()

    def _sync(self) -> None:
        """Bring the gate in line with the operator: hold, release, halt on e-stop."""
        with self._lock:
            holding = self.operator.holding
            if holding and not self._held:
                self._held = True
                self.clock.stop()
                for task in self._tasks:
                    if task.live:
                        task._hold()
            elif not holding and self._held:
                self._held = False
                self.clock.start()
                self._tasks = [t for t in self._tasks if t.live]
                for task in self._tasks:
                    task._start()
            if self._held and self.operator.estopped:
                self.robot.halt()
