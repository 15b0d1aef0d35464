"""``retry`` ticks as BehaviorTree.CPP v4 ticks ``RetryUntilSuccessful``, checked tick by tick against BT.CPP itself.

A child that ran (RUNNING on an earlier tick) and then fails starts again within the
same tick; one that fails on the tick it started waits for the next. The closed-loop
arrival relies on it: the check after a corrective step starts on the tick the step
ends (trees/subtrees/closed_loop.yaml). ``repeat`` keeps py_trees' timing.
"""

from __future__ import annotations

from collections.abc import Callable

import behaviortreepy as bt
import py_trees
import pytest
from py_trees.common import Status

from vinum_bt.tree import build_tree, load_tree
from vinum_bt.tree.kinds import DECORATORS

Log = list[tuple[int, str]]


def _btcpp(body: str, check_ok: Callable[[int], bool], ticks: int = 12) -> tuple[Log, str]:
    """Tick ``body`` in BT.CPP one tick at a time: ``Walk`` is RUNNING for one tick, ``Check`` answers ``check_ok(call)``."""
    log: Log = []
    tick = [0]
    calls = [0]
    factory = bt.BehaviorTreeFactory()

    def walk_start(_node: object) -> bt.NodeStatus:
        log.append((tick[0], "walk-start"))
        return bt.NodeStatus.RUNNING

    def walk_done(_node: object) -> bt.NodeStatus:
        log.append((tick[0], "walk-done"))
        return bt.NodeStatus.SUCCESS

    def check(_node: object) -> bt.NodeStatus:
        ok = check_ok(calls[0])
        calls[0] += 1
        log.append((tick[0], "check+" if ok else "check-"))
        return bt.NodeStatus.SUCCESS if ok else bt.NodeStatus.FAILURE

    factory.register_simple_stateful_action("Walk", walk_start, walk_done)
    factory.register_simple_action("Check", check)
    tree = factory.create_tree_from_text(f'<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T">{body}</BehaviorTree></root>')
    status = bt.NodeStatus.RUNNING
    for tick[0] in range(ticks):
        status = tree.tick_exactly_once()
        if status != bt.NodeStatus.RUNNING:
            break
    return log, status.name


class _Walk(py_trees.behaviour.Behaviour):
    def __init__(self, log: Log, tick: list[int]) -> None:
        super().__init__("Walk")
        self.log, self.clock, self.started = log, tick, False

    def initialise(self) -> None:
        self.started = False

    def update(self) -> Status:
        if not self.started:
            self.started = True
            self.log.append((self.clock[0], "walk-start"))
            return Status.RUNNING
        self.log.append((self.clock[0], "walk-done"))
        return Status.SUCCESS


class _Check(py_trees.behaviour.Behaviour):
    def __init__(self, log: Log, tick: list[int], ok: Callable[[int], bool]) -> None:
        super().__init__("Check")
        self.log, self.clock, self.ok, self.calls = log, tick, ok, 0

    def update(self) -> Status:
        ok = self.ok(self.calls)
        self.calls += 1
        self.log.append((self.clock[0], "check+" if ok else "check-"))
        return Status.SUCCESS if ok else Status.FAILURE


def _vinum(decorator: str, count: int, child: str, check_ok: Callable[[int], bool], ticks: int = 12) -> tuple[Log, str]:
    """The same tree with the tree language's ``decorator`` class: ``child`` is walk, check or both (walk then check)."""
    log: Log = []
    tick = [0]
    walk, chk = _Walk(log, tick), _Check(log, tick, check_ok)
    body: py_trees.behaviour.Behaviour = {"walk": walk, "check": chk}.get(child) or py_trees.composites.Sequence("S", memory=True, children=[walk, chk])
    kind = DECORATORS[decorator]
    root = kind.cls(name="D", child=body, **{next(iter(kind.params)): count})
    for tick[0] in range(ticks):
        root.tick_once()
        if root.status != Status.RUNNING:
            break
    return log, root.status.name


CASES = [
    # a walk then a check that fails twice: the walk starts again on the tick the check failed
    ("retry", '<RetryUntilSuccessful num_attempts="5"><Sequence><Walk/><Check/></Sequence></RetryUntilSuccessful>', 5, "walk-check", lambda n: n >= 2),
    # ... and the retry gives up after its attempts, on the tick the last one failed
    ("retry", '<RetryUntilSuccessful num_attempts="2"><Sequence><Walk/><Check/></Sequence></RetryUntilSuccessful>', 2, "walk-check", lambda n: False),
    # a check that fails on the tick it starts is tried again on the next tick
    ("retry", '<RetryUntilSuccessful num_attempts="5"><Check/></RetryUntilSuccessful>', 5, "check", lambda n: n >= 2),
]


@pytest.mark.parametrize(("decorator", "xml", "count", "child", "check_ok"), CASES)
def test_retry_ticks_as_btcpp_does(decorator: str, xml: str, count: int, child: str, check_ok: Callable[[int], bool]) -> None:
    ours = _vinum(decorator, count, child.replace("walk-check", "both"), check_ok)
    theirs = _btcpp(xml, check_ok)
    assert ours == theirs


def test_the_first_case_restarts_within_the_tick() -> None:
    """What the comparison above pins, spelled out: py_trees' own Retry would lose a tick after each failure."""
    log, status = _vinum("retry", 5, "both", lambda n: n >= 2)
    assert status == "SUCCESS"
    assert log == [
        (0, "walk-start"),
        (1, "walk-done"),
        (1, "check-"),
        (1, "walk-start"),
        (2, "walk-done"),
        (2, "check-"),
        (2, "walk-start"),
        (3, "walk-done"),
        (3, "check+"),
    ]


def test_the_tree_language_builds_these_classes() -> None:
    root = build_tree(load_tree("demo"), context=None)  # type: ignore[arg-type]
    retries = [node for node in root.iterate() if isinstance(node, py_trees.decorators.Retry)]
    assert retries and all(type(node) is DECORATORS["retry"].cls for node in retries)
    assert DECORATORS["retry"].cls is not py_trees.decorators.Retry and DECORATORS["retry"].xml_tag == "Retry"  # py_trees' XML tag and parameter
    assert DECORATORS["repeat"].cls is py_trees.decorators.Repeat
