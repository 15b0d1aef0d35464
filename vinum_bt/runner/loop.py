"""The tick loop: tick a built tree at a fixed rate on the robot's clock until it ends.

:class:`Runner` owns nothing but time and stopping. It

* publishes the tree's structure (a ``tree`` event) before the first tick,
* ticks the root at ``rate_hz``; between ticks it advances a simulated robot's time
  (:class:`vinum_bt.robot.interface.Steppable`) or sleeps on the wall clock,
* paces a simulated robot at ``context.speed`` times real time (``1``: real time, as
  the field; ``None``: as fast as the computer goes): after each step it waits until the
  wall clock has caught up with the simulated time; a simulator slower than asked
  runs as fast as it can and is not made to catch up later; while the operator holds
  the robot (pause or e-stop) it ticks at ``rate_hz`` of wall time whatever the
  speed, since only a person ends a hold and the mission clock stands still meanwhile,
* publishes a ``tick`` event after every tick, its ``mission`` values with the robot's
  ``pose`` and, under ``blackboard``, the port values that changed in the tick
  (:class:`vinum_bt.runner.blackboard.PortValues`),
* stops at SUCCESS or FAILURE, on :meth:`Runner.request_stop` (Ctrl-C / SIGTERM
  from the CLI), or when ``max_time`` seconds of mission time have passed; on a
  stop it terminates the running behaviours (which cancel their goals in
  ``terminate()``) and halts the robot,
* stops when a must-deliver record fails (the ledger, the trial log, the MCAP
  recording: :attr:`EventStream.failure <vinum_bt.runner.events.EventStream.failure>`,
  or a :class:`~vinum_bt.errors.RecordError` out of a leaf): the operator's e-stop
  holds and halts the robot at once, from inside the tick, and the run ends with
  reason ``record_failed`` (exit code 3),
* ends the run when a node raises an unexpected exception (a leaf's bug, not a
  :class:`~vinum_bt.errors.VinumError`, which is the user's to fix and propagates):
  the reason is ``error`` and :attr:`RunResult.fault` names the node's path and the
  message, so the caller still writes its report and exits 1 without a traceback,
* publishes a last ``run_ended`` mission event: the status, why it ended, the
  tips of the running path that got terminated (and the error, if any), and what
  was left undone.

A tree that ends in SUCCESS while a leaf reported its job not fully done
(:meth:`~vinum_bt.runner.context.MissionContext.incomplete`: a row with skipped,
failed or suspected-missing vines) ends as ``incomplete``, exit code 4.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass

import py_trees
from py_trees.common import Status
from py_trees.ports import PortsMixin

from vinum_bt.errors import RECORD_EXIT_CODE, RecordError, VinumError
from vinum_bt.events import NodeInfo, NodeStatus, RunEnded, TickEvent, TreeEvent
from vinum_bt.robot.interface import Steppable
from vinum_bt.runner.blackboard import PortValues
from vinum_bt.runner.context import MissionContext

__all__ = ["Runner", "RunResult", "describe_tree", "node_path", "preorder", "INCOMPLETE_EXIT"]

INCOMPLETE_EXIT = 4
"""The exit code of a mission that ended in SUCCESS with work left undone."""


@dataclass(frozen=True)
class RunResult:
    """How a run ended: the root's status, ticks done, mission seconds, and why."""

    status: Status
    ticks: int
    duration: float
    reason: str  # "success" | "incomplete" | "failure" | "interrupted" | "timeout" | "record_failed" | "error"
    error: RecordError | None = None  # the must-deliver record that failed
    fault: str = ""  # reason "error": "<node path>: <exception type>: <message>"
    incomplete: tuple[str, ...] = ()  # what was left undone (headlines), for "incomplete"

    @property
    def exit_code(self) -> int:
        """0 on SUCCESS, 4 on SUCCESS with work left undone, 1 on FAILURE, timeout or a node's error, 3 when a record failed, 130 when interrupted."""
        return {"success": 0, "incomplete": INCOMPLETE_EXIT, "interrupted": 130, "record_failed": RECORD_EXIT_CODE}.get(self.reason, 1)


def node_path(node: py_trees.behaviour.Behaviour) -> str:
    """The node's path from the root: names joined by ``/``."""
    names = []
    current: py_trees.behaviour.Behaviour | None = node
    while current is not None:
        names.append(current.name)
        current = current.parent
    return "/".join(reversed(names))


def _raising_node(exc: BaseException, nodes: list[py_trees.behaviour.Behaviour]) -> py_trees.behaviour.Behaviour | None:
    """The innermost node of the tree whose method is on ``exc``'s traceback."""
    ids = {id(n) for n in nodes}
    found = None
    for frame, _ in traceback.walk_tb(exc.__traceback__):
        candidate = frame.f_locals.get("self")
        if id(candidate) in ids:
            found = candidate
    return found


def preorder(root: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
    """Every node, parents before their children (py_trees' ``iterate`` is post-order)."""
    nodes: list[py_trees.behaviour.Behaviour] = []
    stack = [root]
    while stack:
        node = stack.pop()
        nodes.append(node)
        stack.extend(reversed(node.children))
    return nodes


def _ports_of(node: py_trees.behaviour.Behaviour) -> dict[str, str]:
    if not isinstance(node, PortsMixin) or getattr(node, "_blackboard_client", None) is None:
        return {}
    return {port: node._get_blackboard_key(port) for port in [*node.input_ports(), *node.output_ports()]}


def describe_tree(root: py_trees.behaviour.Behaviour) -> tuple[NodeInfo, ...]:
    """The static :class:`NodeInfo` of every node, in depth-first order."""
    infos = []
    for node in preorder(root):
        infos.append(
            NodeInfo(
                id=str(node.id),
                parent=str(node.parent.id) if node.parent is not None else None,
                name=node.name,
                path=node_path(node),
                type=getattr(node, "behaviour_class_name", type(node).__name__),
                ports=_ports_of(node),
                children=tuple(str(c.id) for c in node.children),
            )
        )
    return tuple(infos)


class Runner:
    """Tick ``root`` at ``rate_hz`` with ``context`` until it ends or is stopped."""

    def __init__(
        self,
        root: py_trees.behaviour.Behaviour,
        context: MissionContext,
        *,
        rate_hz: float = 10.0,
        tree_name: str = "",
        source: str = "",
        meta: dict | None = None,
        max_time: float | None = None,
    ) -> None:
        if rate_hz <= 0:
            raise ValueError("rate_hz must be positive")
        self.root = root
        self.context = context
        self.period = 1.0 / rate_hz
        self.tree_name = tree_name or root.name
        self.source = source
        self.meta = dict(meta or {})
        self.max_time = max_time
        self._stop = threading.Event()
        self._nodes = preorder(root)
        self._values = PortValues(_ports_of(n) for n in self._nodes)
        self.ticks = 0
        context.events.on_failure(self._record_failed)

    def request_stop(self) -> None:
        """Ask the loop to stop after the current tick (safe from a signal handler)."""
        self._stop.set()

    def _record_failed(self, _error: RecordError) -> None:
        """A must-deliver record failed: hold the robot now, stop after this tick."""
        self.context.operator.estop(who="runner")
        self._stop.set()

    def _snapshot(self) -> TickEvent:
        nodes = tuple(NodeStatus(str(n.id), n.status.name, n.feedback_message) for n in self._nodes)
        mission = dict(self.context.shown)
        mission["pose"] = self.context.robot.base_pose()
        changed = self._values.changes()
        if changed:
            mission["blackboard"] = changed
        return TickEvent(self.ticks, self.context.now(), self.root.status.name, nodes, mission)

    def _shutdown(self) -> tuple[list[str], str]:
        """Terminate what still runs (leaves cancel their tasks), halt the robot.

        Returns the tips of the running path: the RUNNING nodes none of whose children
        runs (usually leaves; a decorator such as ``repeat`` between two iterations),
        and the error of a node that raised while terminating ("" when none did).
        """
        running = [node_path(n) for n in self._nodes if n.status == Status.RUNNING and not any(c.status == Status.RUNNING for c in n.children)]
        error = ""
        try:
            if self.root.status == Status.RUNNING:
                self.root.stop(Status.INVALID)
        except Exception as exc:
            error = self._describe(exc)
        finally:
            self.context.robot.halt()
        return running, error

    def _describe(self, exc: Exception) -> str:
        """``<path of the node that raised>: <exception type>: <message>``."""
        node = _raising_node(exc, self._nodes)
        return f"{node_path(node) if node is not None else self.tree_name}: {type(exc).__name__}: {exc}"

    def run(self, max_ticks: int | None = None) -> RunResult:
        """Tick until the root ends (or a stop/timeout); returns how it ended."""
        robot = self.context.robot
        stepper = robot if isinstance(self.context.adapter, Steppable) and isinstance(robot, Steppable) else None  # the gate steps the adapter
        start = self.context.now()
        events = self.context.events
        events.publish(TreeEvent(self.tree_name, self.source, describe_tree(self.root), self.meta))
        reason, fault = "interrupted", ""
        next_wall = time.monotonic()
        try:
            while not self._stop.is_set():
                try:
                    self.root.tick_once()
                except RecordError as exc:  # a leaf's ledger write failed
                    events.fail(exc)
                except VinumError:
                    raise
                except Exception as exc:  # a node's bug: end the run, name the node, keep the records
                    reason, fault = "error", self._describe(exc)
                    break
                self.ticks += 1
                events.publish(self._snapshot())
                if events.failure is not None:
                    break
                status = self.root.status
                if status == Status.SUCCESS:
                    reason = "incomplete" if self.context.shortfalls else "success"
                    break
                if status == Status.FAILURE:
                    reason = "failure"
                    break
                if (max_ticks is not None and self.ticks >= max_ticks) or (self.max_time is not None and self.context.now() - start >= self.max_time):
                    reason = "timeout"
                    break
                if stepper is not None:
                    stepper.advance(self.period)  # the gate steps the adapter under its lock
                    if self.context.operator.holding:  # only a person ends a hold: wait for them in real time, not flat out
                        next_wall = time.monotonic()
                        self._stop.wait(self.period)
                    elif self.context.speed is not None:
                        next_wall = max(next_wall + self.period / self.context.speed, time.monotonic() - self.period)
                        self._stop.wait(max(0.0, next_wall - time.monotonic()))
                else:
                    next_wall += self.period
                    self._stop.wait(max(0.0, next_wall - time.monotonic()))
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            final = self.root.status
            terminated, stop_fault = self._shutdown()
        if stop_fault and not fault:
            reason, fault = "error", stop_fault
        if fault:
            final = Status.FAILURE
        if events.failure is not None:
            reason = "record_failed"
        undone = tuple(self.context.shortfalls)
        result = RunResult(final, self.ticks, self.context.now() - start, reason, events.failure, fault, undone)
        error = str(events.failure) if events.failure is not None else fault or None
        self.context.emit(RunEnded(status=final.name, reason=reason, ticks=self.ticks, terminated=terminated, incomplete=list(undone), error=error), source="runner")
        return result
