"""py_trees forms of the two BT.CPP v4 nodes py_trees has no class for.

A BT.CPP tree read by vinum keeps BT.CPP's meaning, so these two nodes of BT.CPP's
standard library are given py_trees classes with BT.CPP's behaviour:

* :class:`SequenceWithMemory` -- a sequence that, after a child fails, resumes at that
  child on its next tick instead of restarting from the first one (a halt does not
  reset it either); only finishing all children does;
* :class:`Delay` -- waits ``duration`` seconds (wall clock, as py_trees' ``Timeout``)
  returning RUNNING, then ticks its child and returns the child's status; it waits
  again after the child finished.

They are the tree language's ``sequence_with_memory`` and ``delay`` node types
(:mod:`~vinum_bt.tree.kinds`).
"""

import time
from collections.abc import Iterator, Sequence

import py_trees
from py_trees.common import Status

__all__ = ["SequenceWithMemory", "Delay"]


class SequenceWithMemory(py_trees.composites.Sequence):
    """BT.CPP's SequenceWithMemory: a failed child is ticked again next time, its done siblings are not."""

    def __init__(self, name: str, children: Sequence[py_trees.behaviour.Behaviour] | None = None) -> None:
        super().__init__(name=name, memory=True, children=list(children or []))
        self._resume: py_trees.behaviour.Behaviour | None = None

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self._resume is not None and self.status != Status.RUNNING:
            self.status = Status.RUNNING  # resume where it stopped (py_trees would restart)
            self.current_child = self._resume
        yield from super().tick()
        self._resume = None if self.status == Status.SUCCESS else self.current_child


class Delay(py_trees.decorators.Decorator):
    """BT.CPP's Delay: RUNNING for ``duration`` seconds, then the child's status."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration: float) -> None:
        super().__init__(name=name, child=child)
        self.duration = duration
        self._ready_at: float | None = None

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self._ready_at is None:
            self._ready_at = time.monotonic() + self.duration
        if time.monotonic() < self._ready_at:
            self.status = Status.RUNNING
            yield self
            return
        yield from super().tick()
        if self.status != Status.RUNNING:
            self._ready_at = None

    def update(self) -> Status:
        return self.decorated.status

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self._ready_at = None
