"""The tick loop: exit status, the event stream it publishes, and stopping a running leaf."""

from __future__ import annotations

import py_trees
from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.events import GoalSent, RunEnded, TickEvent, TreeEvent
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class StepRobot:
    """A minimal Steppable robot for loop tests: tasks finish after ``task_time`` seconds."""

    def __init__(self, task_time: float = 0.5) -> None:
        self.clock = _Clock()
        self.profile = RobotProfile("test", 0.9, (0.0, 0.0))
        self.task_time = task_time
        self.tasks: list[tuple[float, ManualTask]] = []
        self.halted = 0
        self.on_advance = None

    def frame(self):
        return None

    def base_pose(self) -> Pose2D:
        return Pose2D(0.0, 0.0, 0.0)

    def navigate(self, goal: Pose2D) -> ManualTask:
        task = ManualTask()
        task.set_active()
        self.tasks.append((self.clock.t + self.task_time, task))
        return task

    def prune(self, vine):
        return self.navigate(Pose2D(0, 0))

    def halt(self) -> None:
        self.halted += 1
        for _, task in self.tasks:
            task.cancel()

    def advance(self, dt: float) -> None:
        self.clock.t += dt
        for due, task in self.tasks:
            if due <= self.clock.t:
                task.finish(TaskStatus.SUCCEEDED)
        if self.on_advance:
            self.on_advance(self.clock.t)


class Walk(MissionLeaf, register=False):
    """Send a goal and wait for it; cancel it when terminated early."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def initialise(self) -> None:
        self.task = self.context.robot.navigate(Pose2D(1.0, 0.0))
        self.emit(GoalSent(x=1.0))

    def update(self) -> Status:
        status = self.task.status()
        if status == TaskStatus.SUCCEEDED:
            return Status.SUCCESS
        return Status.FAILURE if status.done else Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and not self.task.status().done:
            self.task.cancel()


def _built(leaf_count: int, robot: StepRobot) -> tuple[py_trees.behaviour.Behaviour, MissionContext, list]:
    context = MissionContext(robot=robot)
    leaves = []
    for i in range(leaf_count):
        leaf = Walk(name=f"Walk{i}", context=context)
        leaf.setup_ports()
        leaves.append(leaf)
    root = py_trees.composites.Sequence("Mission", memory=True, children=leaves)
    seen: list = []
    context.events.subscribe(seen.append)
    return root, context, seen


def test_success_publishes_tree_then_ticks_and_exits_zero() -> None:
    robot = StepRobot(task_time=0.3)
    root, context, seen = _built(2, robot)
    result = Runner(root, context, rate_hz=10).run()
    assert result.status == Status.SUCCESS and result.exit_code == 0
    assert isinstance(seen[0], TreeEvent)
    assert [n.name for n in seen[0].nodes] == ["Mission", "Walk0", "Walk1"]
    ticks = [e for e in seen if isinstance(e, TickEvent)]
    assert len(ticks) == result.ticks
    assert [t.seq for t in ticks] == list(range(1, result.ticks + 1))
    assert ticks[-1].status == "SUCCESS"
    assert sum(isinstance(e, GoalSent) for e in seen) == 2
    # simulated time moved by one period per tick, not by the wall clock
    assert abs(result.duration - (result.ticks - 1) * 0.1) < 1e-9


def test_failure_exits_one() -> None:
    robot = StepRobot()
    context = MissionContext(robot=robot)
    root = py_trees.composites.Sequence("Mission", memory=True, children=[py_trees.behaviours.Failure("Nope")])
    result = Runner(root, context).run()
    assert result.status == Status.FAILURE and result.exit_code == 1


def test_stop_request_terminates_the_running_leaf_and_cancels_its_goal() -> None:
    robot = StepRobot(task_time=100.0)
    root, context, seen = _built(1, robot)
    runner = Runner(root, context, rate_hz=10)
    robot.on_advance = lambda t: runner.request_stop() if t >= 1.0 else None
    result = runner.run()
    assert result.reason == "interrupted" and result.exit_code == 130
    ((_, task),) = robot.tasks
    assert task.status() == TaskStatus.CANCELLED
    assert root.status == Status.INVALID
    assert robot.halted == 1
    ended = [e for e in seen if isinstance(e, RunEnded)]
    assert ended[-1].data["reason"] == "interrupted" and ended[-1].data["terminated"] == ["Mission/Walk0"]


def test_timeout_stops_after_max_time() -> None:
    robot = StepRobot(task_time=100.0)
    root, context, _ = _built(1, robot)
    result = Runner(root, context, rate_hz=10, max_time=2.0).run()
    assert result.reason == "timeout" and result.exit_code == 1
    assert robot.tasks[0][1].status() == TaskStatus.CANCELLED


def test_a_broken_subscriber_is_dropped_and_the_run_goes_on() -> None:
    robot = StepRobot(task_time=0.2)
    root, context, seen = _built(1, robot)

    def broken(event) -> None:
        raise RuntimeError("viewer bug")

    context.events.subscribe(broken)
    result = Runner(root, context).run()
    assert result.status == Status.SUCCESS
    assert len(context.events.errors) == 1 and "viewer bug" in context.events.errors[0]


class Crash(MissionLeaf, register=False):
    """RUNNING for two ticks, then a bug: raises (in update, or in terminate when stopped)."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, context: MissionContext, in_terminate: bool = False) -> None:
        super().__init__(name=name, context=context)
        self.in_terminate, self.ticked = in_terminate, 0

    def update(self) -> Status:
        self.ticked += 1
        if self.ticked == 3 and not self.in_terminate:
            raise KeyError("no such vine")
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if self.in_terminate and new_status == Status.INVALID:
            raise RuntimeError("cannot cancel")


def test_a_leaf_that_raises_ends_the_run_naming_it_and_stops_what_runs() -> None:
    robot = StepRobot(task_time=100.0)
    root, context, seen = _built(1, robot)
    crash = Crash("Crash", context)
    crash.setup_ports()
    root = py_trees.composites.Parallel("Both", policy=py_trees.common.ParallelPolicy.SuccessOnAll(), children=[root, crash])
    result = Runner(root, context, rate_hz=10).run()
    assert result.reason == "error" and result.exit_code == 1 and result.status == Status.FAILURE
    assert result.fault == "Both/Crash: KeyError: 'no such vine'"
    assert robot.tasks[0][1].status() == TaskStatus.CANCELLED and robot.halted == 1  # Walk0 was terminated
    ended = [e for e in seen if isinstance(e, RunEnded)]
    assert ended[-1].data["reason"] == "error" and ended[-1].data["error"] == result.fault


def test_a_leaf_that_raises_while_terminated_still_halts_the_robot() -> None:
    robot = StepRobot(task_time=100.0)
    context = MissionContext(robot=robot)
    crash = Crash("Crash", context, in_terminate=True)
    crash.setup_ports()
    root = py_trees.composites.Sequence("Mission", memory=True, children=[crash])
    runner = Runner(root, context, rate_hz=10)
    robot.on_advance = lambda t: runner.request_stop() if t >= 0.5 else None
    result = runner.run()
    assert result.reason == "error" and result.fault == "Mission/Crash: RuntimeError: cannot cancel"
    assert robot.halted == 1
