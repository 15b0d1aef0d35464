"""py_trees forms of BT.CPP v4 nodes: two py_trees has no class for, and BT.CPP's retry and repeat timing.

A BT.CPP tree read by vinum keeps BT.CPP's meaning, so these two nodes of BT.CPP's
standard library are given py_trees classes with BT.CPP's behaviour:

* :class:`SequenceWithMemory` -- a sequence that, after a child fails, resumes at that
  child on its next tick instead of restarting from the first one (a halt does not
  reset it either); only finishing all children does;
* :class:`Delay` -- waits ``duration`` seconds (wall clock, as py_trees' ``Timeout``)
  returning RUNNING, then ticks its child and returns the child's status; it waits
  again after the child finished.

They are the tree language's ``sequence_with_memory`` and ``delay`` node types
(:mod:`~vinum_bt.tree.kinds`). Its ``retry`` and ``repeat`` are py_trees' own
decorators, with py_trees' parameters, ticked as BT.CPP v4 ticks its
``RetryUntilSuccessful`` and ``Repeat``:

* :class:`Retry` and :class:`Repeat` -- a child that ran (RUNNING on an earlier tick)
  and then fails (retry) or succeeds (repeat) is ticked again *within the same tick*,
  as long as attempts or cycles are left; a child that ends on the tick it started is
  ticked again on the next tick. py_trees' own classes always wait a tick, which
  costs a closed-loop arrival one idle tick between a corrective step and the check
  after it (``trees/subtrees/closed_loop.yaml``).
"""

import time
from collections.abc import Callable, Iterator, Sequence

import py_trees
from py_trees.common import Status

__all__ = ["SequenceWithMemory", "Delay", "Retry", "Repeat"]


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


def _tick_again_at_once(decorator: py_trees.decorators.Decorator, again: Status, more: Callable[[], bool], count: Callable[[], None]) -> Iterator[py_trees.behaviour.Behaviour]:
    """Tick ``decorator`` (a Retry or Repeat) the way BT.CPP v4 does: re-tick its child in this tick while it ran and ended ``again``.

    ``more()`` says whether an attempt or cycle is left after this one; ``count()``
    records the one that just ended (the decorator's ``update`` records the last).
    """
    if decorator.status != Status.RUNNING:
        decorator.initialise()
    child = decorator.decorated
    while True:
        ran = child.status == Status.RUNNING
        yield from child.tick()
        if not (ran and child.status == again and more()):
            break
        count()
    status = decorator.update()
    if status != Status.RUNNING:
        decorator.stop(status)
    decorator.status = status
    yield decorator


class Retry(py_trees.decorators.Retry):
    """py_trees' Retry (``num_failures`` attempts), ticked as BT.CPP's RetryUntilSuccessful: a child that fails after running is tried again at once."""

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        def count() -> None:
            self.failures += 1

        yield from _tick_again_at_once(self, Status.FAILURE, lambda: self.failures + 1 < self.num_failures, count)


class Repeat(py_trees.decorators.Repeat):
    """py_trees' Repeat (``num_success`` cycles, -1 forever), ticked as BT.CPP's Repeat: a child that succeeds after running starts again at once."""

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        def count() -> None:
            self.success += 1

        yield from _tick_again_at_once(self, Status.SUCCESS, lambda: self.num_success == -1 or self.success + 1 < self.num_success, count)
