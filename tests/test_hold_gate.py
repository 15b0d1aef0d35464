"""The hold gate: the operator's pause and e-stop stop every motion, whichever leaf runs.

The leaves that move the robot are not listed by hand: a first mission runs with a
recording port under the gate, and every leaf that called ``navigate`` or ``prune``
is found from the call stack. Only ``NavigateTo`` and ``PauseForPruning`` may move it:
every other motion (the closed loop's staging walk and corrective steps) is tree
structure, a ``NavigateTo`` node of its own. Then, for each moving node (by its name in
the tree, so the walk to a vine and a corrective step are held separately) and for each input channel
(the terminal's keys, the dashboard's button), a mission is held at a random one of
that leaf's motions: the robot must stand (less than 2 cm of true motion while held),
nothing may reach the robot while held, and after the release the row completes.
"""

from __future__ import annotations

import inspect
import json
import random
from dataclasses import dataclass, field
from typing import Any

import py_trees
import pytest
from field_helpers import SHORT_ROW

from vinum_bt.events import TickEvent
from vinum_bt.robot.gate import HoldGate
from vinum_bt.robot.interface import PruneRequest
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.runner.operator import Operator
from vinum_bt.tasks import TaskStatus
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D
from vinum_bt.viz.dashboard import Dashboard
from vinum_bt.viz.tui import apply_key


def _calling_leaf() -> str:
    """``Class Name`` of the py_trees leaf whose code is on the stack (the node moving the robot)."""
    for frame in inspect.stack()[2:]:
        owner = frame.frame.f_locals.get("self")
        if isinstance(owner, py_trees.behaviour.Behaviour) and not owner.children:
            return f"{type(owner).__name__} {owner.name}"
    return "?"


@dataclass
class MotionLog:
    """A pass-through robot port that records who asks for motion, and when."""

    robot: Any
    calls: list[tuple[str, str, float]] = field(default_factory=list)  # (leaf, what, sim time)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.robot, name)

    def navigate(self, goal: Pose2D) -> Any:
        self.calls.append((_calling_leaf(), "navigate", self.robot.clock.now()))
        return self.robot.navigate(goal)

    def prune(self, vine: PruneRequest) -> Any:
        self.calls.append((_calling_leaf(), "prune", self.robot.clock.now()))
        return self.robot.prune(vine)

    def halt(self) -> None:
        self.robot.halt()

    def advance(self, dt: float) -> None:
        self.robot.advance(dt)

    def close(self) -> None:
        self.robot.close()


def _mission(on_tick: Any = None, params: dict | None = None) -> tuple[Any, MotionLog, MissionContext]:
    py_trees.blackboard.Blackboard.clear()
    sim = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    log = MotionLog(sim)
    context = MissionContext(robot=log)
    if on_tick is not None:
        context.events.subscribe(lambda e: on_tick(e, context, log) if e.kind == "tick" else None)
    root = build_tree(load_tree("vineyard_row", params=params or {}), context)
    result = Runner(root, context, rate_hz=10.0, max_time=600.0).run()
    return result, log, context


@pytest.fixture(scope="module")
def movers() -> dict[str, int]:
    """Every leaf node (``Class Name``) that moved the robot in a whole mission, with how many motions it asked for."""
    result, log, _ = _mission()
    assert result.reason == "success"
    counts: dict[str, int] = {}
    for leaf, _, _ in log.calls:
        counts[leaf] = counts.get(leaf, 0) + 1
    return counts


@pytest.mark.slow
def test_the_recording_port_finds_the_leaves_that_move_the_robot(movers):
    assert "?" not in movers  # every motion was traced to a leaf
    classes = {mover.split()[0] for mover in movers}
    assert classes == {"NavigateTo", "PauseForPruning"}, f"only NavigateTo and PauseForPruning move the robot, not {sorted(classes - {'NavigateTo', 'PauseForPruning'})}"
    names = {mover.split()[1].rsplit(".", 1)[-1] for mover in movers}
    assert {"GoToVine", "CorrectiveStep"} <= names  # the closed loop's corrective steps are NavigateTo nodes of the tree


CHANNELS = {
    "terminal": (lambda op: apply_key(op, "p"), lambda op: apply_key(op, "r")),
    "dashboard-pause": (
        lambda op: Dashboard(port=0, operator=op).control(json.dumps({"type": "operator", "what": "pause"})),
        lambda op: Dashboard(port=0, operator=op).control(json.dumps({"type": "operator", "what": "resume"})),
    ),
    "dashboard-estop": (
        lambda op: Dashboard(port=0, operator=op).control(json.dumps({"type": "operator", "what": "estop"})),
        lambda op: Dashboard(port=0, operator=op).control(json.dumps({"type": "operator", "what": "clear_estop"})),
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("channel", sorted(CHANNELS))
def test_a_hold_during_any_moving_leaf_stops_the_robot_and_the_row_completes(movers, channel):
    hold, release = CHANNELS[channel]
    rng = random.Random(f"{channel}")
    for leaf, n in sorted(movers.items()):
        target = rng.randrange(n)  # hold at a random one of this leaf's motions
        state: dict[str, Any] = {"seen": 0, "held_at": None, "pose": None, "moved": 0.0, "sent_while_held": 0, "held_ticks": 0}

        def on_tick(event: Any, context: MissionContext, log: MotionLog, leaf: str = leaf, target: int = target, state: dict = state) -> None:
            sim = log.robot
            if state["held_at"] is None:
                mine = [c for c in log.calls if c[0] == leaf]
                if len(mine) > target:
                    hold(context.operator)
                    state["held_at"] = len(log.calls)
                    state["pose"] = sim.true_pose()
                return
            if state["held_ticks"] < 50:  # 5 s held
                state["held_ticks"] += 1
                state["moved"] = max(state["moved"], sim.true_pose().distance_to(state["pose"]))
                state["sent_while_held"] = len(log.calls) - state["held_at"]
                if state["held_ticks"] == 50:
                    release(context.operator)

        result, log, context = _mission(on_tick)
        assert state["held_at"] is not None, f"{leaf}: never reached motion {target}"
        assert state["moved"] < 0.02, f"{channel} during {leaf}: the robot moved {state['moved'] * 100:.1f} cm while held"
        assert state["sent_while_held"] == 0, f"{channel} during {leaf}: {state['sent_while_held']} motion(s) reached the robot while held"
        assert result.reason == "success", f"{channel} during {leaf}: the row did not complete after the release ({result.reason})"


def test_the_gate_holds_tasks_resends_them_and_stops_the_mission_clock():
    sim = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    operator = Operator()
    gate = HoldGate(sim, operator)
    task = gate.navigate(Pose2D(2.0, -1.0, 0.0))
    gate.advance(1.0)
    assert task.status() is TaskStatus.ACTIVE
    t0 = gate.clock.now()
    operator.pause(who="test")
    assert task.status() is TaskStatus.ACTIVE and task.feedback() == {"held": True}
    later = gate.prune(PruneRequest(1, 2.0, 0.0))  # asked for while held: not sent
    start = sim.true_pose()
    gate.advance(5.0)
    assert sim.true_pose().distance_to(start) < 1e-9
    assert gate.clock.now() == pytest.approx(t0)  # the mission clock stood still
    assert not sim.scoring.arrivals  # the prune never reached the robot
    operator.resume(who="test")
    gate.advance(0.5)
    assert gate.clock.now() == pytest.approx(t0 + 0.5)
    assert sim.true_pose().distance_to(start) > 0.01  # the goal went out again
    assert len(sim.scoring.arrivals) == 1 and later.status() is TaskStatus.ACTIVE


def test_an_estop_halts_the_robot_from_the_operators_thread():
    import threading

    sim = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    operator = Operator()
    gate = HoldGate(sim, operator)
    task = gate.navigate(Pose2D(3.0, -1.0, 0.0))
    gate.advance(0.5)
    inner = task._inner
    thread = threading.Thread(target=operator.estop, kwargs={"who": "dashboard"})
    thread.start()
    thread.join()
    assert inner.status() is TaskStatus.CANCELLED  # cancelled on the robot before any further tick
    assert task.status() is TaskStatus.ACTIVE  # the leaf's task is held, not ended
    task.cancel()  # a leaf giving up while held ends it at once, nothing is sent
    assert task.status() is TaskStatus.CANCELLED
    operator.clear_estop(who="test")
    assert task._inner is None


def test_a_goal_sent_while_held_preempts_the_held_one():
    sim = make_sim_robot(SHORT_ROW, "hyqreal", seed=0)
    operator = Operator()
    gate = HoldGate(sim, operator)
    operator.pause()
    first = gate.navigate(Pose2D(1.0, -1.0, 0.0))
    second = gate.navigate(Pose2D(2.0, -1.0, 0.0))
    assert first.status() is TaskStatus.CANCELLED and second.status() is TaskStatus.ACTIVE
    operator.resume()
    assert sim.scoring.goals == [(2.0, -1.0, 0.0)]  # only the newest goal went out


def test_a_held_flat_out_run_waits_for_the_operator_at_the_tick_rate():
    """A simulated run flat out, held for 0.6 s of wall time: the runner ticks at its rate meanwhile.

    The mission clock stands still while held, so a loop that went on stepping as fast as
    it could would tick thousands of times a second and flood every viewer with frames.
    """
    import threading
    import time

    py_trees.blackboard.Blackboard.clear()
    held_ticks: list[int] = []
    with make_sim_robot(SHORT_ROW, "hyqreal", seed=0) as sim:
        context = MissionContext(robot=sim)  # speed None: flat out
        root = build_tree(load_tree("vineyard_row"), context)
        runner = Runner(root, context, rate_hz=10.0, max_time=600.0)

        def hold_for_a_while(event: Any) -> None:
            if not isinstance(event, TickEvent):
                return
            if event.seq == 30:
                context.operator.pause(who="test")
                threading.Timer(0.6, context.operator.resume, kwargs={"who": "test"}).start()
            if context.operator.holding:
                held_ticks.append(event.seq)

        context.events.subscribe(hold_for_a_while)
        started = time.monotonic()
        result = runner.run()
    assert result.reason == "success"
    assert time.monotonic() - started >= 0.6
    assert 1 <= len(held_ticks) <= 12  # 0.6 s at 10 Hz (a loaded machine ticks fewer, never more)
