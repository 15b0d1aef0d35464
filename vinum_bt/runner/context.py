"""What every leaf is given at build time: the gated robot port, the event stream, the clock.

The tree builder injects one :class:`MissionContext` into every mission leaf (as
``functools.partial(cls, context=ctx)``, the way py_trees' XML parser injects
dependencies), so leaves never import an adapter and never look anything up
globally. The context wraps the adapter it is given in the run's
:class:`~vinum_bt.robot.gate.HoldGate`, so ``context.robot`` -- the only robot a leaf
ever sees -- obeys the operator, and ``context.now()`` is the mission clock, which
stands still while the operator holds. Leaves report what viewers should show through :meth:`MissionContext.show`
(the runner copies it into each tick event) and what happened through
:meth:`MissionContext.emit` (a mission event). A leaf that finds the mission's job not fully done -- vines
skipped, failed or suspected missing, a row that failed its checks -- says so with
:meth:`MissionContext.incomplete`; the runner then ends a SUCCESS as ``incomplete``
(exit code 4, :class:`vinum_bt.runner.loop.RunResult`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from vinum_bt.events import MissionEvent
from vinum_bt.robot.gate import HoldGate
from vinum_bt.runner.events import EventStream
from vinum_bt.runner.operator import Operator

if TYPE_CHECKING:
    from vinum_bt.robot.interface import Robot

__all__ = ["MissionContext"]


@dataclass
class MissionContext:
    """The injected dependencies of one run.

    ``robot`` is the robot port: given any adapter, the context keeps it as ``adapter``
    and puts the hold gate in front of it; ``operator`` the run's operator (pause,
    e-stop, confirmations; every input channel drives it); ``events`` the run's event stream;
    ``shown`` the mission values viewers display (``tracks``, ``row``, ``goal``,
    ``current_vine``, ``detections``, ...), keyed by name, JSON-able after
    :func:`vinum_bt.events.jsonable`; ``services`` holds optional shared
    services by name (``ledger``, ``segmenter`` ...); ``speed`` how many mission
    seconds pass per second of the operator's (wall-clock) time: ``1`` real time (a
    real robot, or a paced simulator), ``None`` an unpaced simulator that no one
    watches (the runner paces a simulator by it); ``shortfalls`` the headlines of what
    the mission left undone (:meth:`incomplete`).
    """

    robot: Robot
    events: EventStream = field(default_factory=EventStream)
    shown: dict[str, Any] = field(default_factory=dict)
    services: dict[str, Any] = field(default_factory=dict)
    operator: Operator = field(default_factory=Operator)
    speed: float | None = None
    shortfalls: list[str] = field(default_factory=list)
    adapter: Robot = field(init=False)

    def __post_init__(self) -> None:
        if isinstance(self.robot, HoldGate):
            self.adapter = self.robot.robot
        else:
            self.adapter = self.robot
            self.robot = HoldGate(self.robot, self.operator)
        attach = getattr(self.adapter, "attach", None)
        if attach is not None:  # the adapter's own part in the run (ROS 2: operator topics, tree status; sim: scoring)
            attach(self.operator, self.events)

    def now(self) -> float:
        """The mission clock: the robot's (simulated or ROS time) with held time left out."""
        return self.robot.clock.now()

    def operator_seconds(self, mission_seconds: float) -> float:
        """``mission_seconds`` in the operator's time (what an operator timeout counts)."""
        return mission_seconds / self.speed if self.speed else mission_seconds

    def emit(self, event: MissionEvent, source: str = "") -> None:
        """Publish the mission ``event`` stamped with the current time and ``source``."""
        self.events.publish(replace(event, t=self.now(), source=source or event.source))

    def incomplete(self, headline: str) -> None:
        """Record that the mission did not do all of its job (``headline`` says what is missing)."""
        self.shortfalls.append(headline)

    def show(self, key: str, value: Any) -> None:
        """Make ``value`` visible to viewers under ``key`` from the next tick on."""
        self.shown[key] = value
