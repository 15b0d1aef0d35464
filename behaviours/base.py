"""The base class of every mission leaf: ports plus the injected mission context."""

from __future__ import annotations

from typing import Any, ClassVar

from py_trees.ports import BehaviourWithPorts

from vinum_bt.events import MissionEvent
from vinum_bt.runner.context import MissionContext
from vinum_bt.tasks import Task
from vinum_bt.validate import Range

__all__ = ["MissionLeaf", "cancel_unfinished"]


def cancel_unfinished(task: Task | None) -> None:
    """Cancel ``task`` unless there is none or it is already done (what ``terminate()`` does)."""
    if task is not None and not task.status().done:
        task.cancel()


class MissionLeaf(BehaviourWithPorts):
    """A ports leaf that receives the run's :class:`MissionContext` at build time.

    Subclasses declare ``INPUT_PORTS``/``OUTPUT_PORTS`` (which registers them in the
    catalogue) and implement ``update()``; long work is started in ``initialise()`` or
    the first ``update()`` and polled on later ticks, and cancelled in ``terminate()``.
    ``PORT_RANGES`` bounds numeric input ports; the loader checks the values against it,
    so ``--set confirm_timeout=-5`` is refused before the robot moves.
    """

    PORT_RANGES: ClassVar[dict[str, Range]] = {}
    MAY_READ_UNSET: ClassVar[frozenset[str]] = frozenset()
    """Required input ports this leaf checks before reading (it fails or waits while the
    key is unset): the loader only warns when nothing writes their key."""

    def __init__(self, name: str, context: MissionContext, **kwargs: Any) -> None:
        super().__init__(name=name, **kwargs)
        self.context = context

    def optional_input(self, port: str, default: Any = None) -> Any:
        """The value of the input ``port``, or ``default`` while its key is unset (a ``required=False`` port nothing has written yet)."""
        return self.get_input(port) if self.blackboard_client.exists(port) else default

    def emit(self, event: MissionEvent) -> None:
        """Publish a mission event from this leaf."""
        self.context.emit(event, source=self.name)
