"""py_trees forms of BT.CPP v4 nodes: two py_trees has no class for, and BT.CPP's retry timing.

A BT.CPP tree read by vinum keeps BT.CPP's meaning, so these two nodes of BT.CPP's
standard library are given py_trees classes with BT.CPP's behaviour:

* :class:`SequenceWithMemory` -- a sequence that, after a child fails, resumes at that
  child on its next tick instead of restarting from the first one (a halt does not
  reset it either); only finishing all children does;
* :class:`Delay` -- waits ``duration`` seconds (wall clock, as py_trees' ``Timeout``)
  returning RUNNING, then ticks its child and returns the child's status; it waits
  again after the child finished.

They are the tree language's ``sequence_with_memory`` and ``delay`` node types
(:mod:`~vinum_bt.tree.kinds`). Its ``retry`` is py_trees' own decorator, with
py_trees' parameter, ticked as BT.CPP v4 ticks its ``RetryUntilSuccessful``
(:class:`Retry`): a child that ran (RUNNING on an earlier tick) and then fails is
tried again *within the same tick*, as long as attempts are left; a child that fails
on the tick it started is tried again on the next tick. py_trees' own class always
waits a tick, which cost a closed-loop arrival one idle tick between a corrective
step and the check after it (``trees/subtrees/closed_loop.yaml``). ``repeat`` keeps
py_trees' timing (docs/tree-format.md).
"""

import time
from collections.abc import Iterator, Sequence

import py_trees
from py_trees.common import Status

__all__ = ["SequenceWithMemory", "Delay", "Retry"]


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


class Retry(py_trees.decorators.Retry):
    """py_trees' Retry (``num_failures`` attempts), ticked as BT.CPP's RetryUntilSuccessful: a child that fails after running is tried again at once."""

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        child = self.decorated
        while True:
            ran = child.status == Status.RUNNING
            yield from child.tick()
            if not (ran and child.status == Status.FAILURE and self.failures + 1 < self.num_failures):
                break
            self.failures += 1  # this attempt failed; ``update`` counts the last one
        status = self.update()
        if status != Status.RUNNING:
            self.stop(status)
        self.status = status
        yield self
