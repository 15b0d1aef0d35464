"""SimRobot: the robot port (:class:`vinum_bt.robot.interface.Robot`) over the simulated vineyard.

It offers exactly what the ROS 2 adapter offers: the newest RGB-D frame, the base
pose *as the robot estimates it*, non-blocking ``navigate``/``prune`` tasks, ``halt``;
and, being :class:`~vinum_bt.robot.interface.Steppable`, it runs on a simulated clock
that the runner advances between ticks, as fast as the CPU allows.

* ``frame()`` renders lazily: only when asked and when at least one camera period
  (``1 / camera.fps``, or ``1 / min(render_rate_hz, camera.fps)`` when a lower rate
  is asked for) of simulated time has passed since the last frame; otherwise it
  returns the newest frame again, as a topic would. The camera's own rate is the
  default because the closed loop's looks wait for new frames: a slower simulated
  camera would charge them time the real one does not.
* ``navigate(goal)`` pre-empts the previous goal (its task ends CANCELLED with
  ``"preempted"``); the task SUCCEEDS when the follower stops at the goal by its own
  estimate, or FAILS when it has not after a generous deadline.
* ``attach(operator, events)`` (called by every ``MissionContext``, as for the
  ROS 2 adapter) listens to the run's events: when the mission reports a vine
  ``reached`` the arrival is scored against the ground truth at that instant
  (:mod:`vinum_bt.robot.sim.scoring`), whether the tree then prunes, dwells or inspects.
* ``prune(request)`` is the moment the arm starts: the vine's arrival is marked pruned
  (scored now if the mission never reported it reached), then the task runs for the
  profile's ``pruning.duration`` and fails with ``pruning.failure_probability``.

Ground truth (``true_pose()``, ``layout``, ``scoring``) is for scoring, plots and
tests; the mission never reads it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from vinum_bt.events import EventSource, Reached, Scored
from vinum_bt.frames import RGBDFrame
from vinum_bt.robot.interface import ClosesOnExit, PruneRequest
from vinum_bt.robot.profile import RobotProfile
from vinum_bt.robot.sim.base import KinematicBase
from vinum_bt.robot.sim.camera import SimCamera
from vinum_bt.robot.sim.layout import make_layout
from vinum_bt.robot.sim.scenario import Scenario
from vinum_bt.robot.sim.scoring import Arrival, ScoreReport, Scoring
from vinum_bt.robot.sim.world import World
from vinum_bt.tasks import ManualTask, TaskStatus
from vinum_bt.types import Pose2D

__all__ = ["SimClock", "SimRobot"]

_PATH_PERIOD = 0.2


class SimClock:
    """Simulated time in seconds, moved only by :meth:`SimRobot.advance`."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class SimRobot(ClosesOnExit):
    """The simulated robot: world, camera, base, scoring, on one simulated clock."""

    def __init__(
        self,
        scenario: Scenario,
        profile: RobotProfile,
        *,
        seed: int = 0,
        noise: bool = True,
        render_rate_hz: float | None = None,
        step_dt: float = 0.05,
        start: Pose2D | None = None,
    ) -> None:
        if (render_rate_hz is not None and render_rate_hz <= 0) or step_dt <= 0:
            raise ValueError("render_rate_hz and step_dt must be positive")
        self.scenario = scenario
        self.profile = profile
        self.seed = seed
        self.clock = SimClock()
        cam_seq, base_seq, arm_seq = np.random.SeedSequence([seed, 4242]).spawn(3)
        self.layout = make_layout(scenario, seed)
        self.world = World(scenario, self.layout, profile.body)
        self.camera = SimCamera(self.world, profile.camera, scenario, np.random.default_rng(cam_seq), noise=noise)
        self.base = KinematicBase(start or scenario.start, profile.motion, profile.errors, np.random.default_rng(base_seq), noise=noise)
        self.scoring = Scoring(
            self.layout,
            profile.approach_offset,
            profile.arm_mount,
            scenario=scenario.name,
            profile=profile.name,
            match_radius=0.5 * scenario.rows.vine_spacing,
            beside_radius=0.25 * scenario.rows.vine_spacing,
            arm_side=profile.arm_side,
        )
        self._arm_rng = np.random.default_rng(arm_seq)
        self.render_period = 1.0 / min(render_rate_hz or profile.camera.fps, profile.camera.fps)
        self.step_dt = step_dt
        self._frame: RGBDFrame | None = None
        self._nav: ManualTask | None = None
        self._nav_deadline = math.inf
        self._prunes: list[tuple[ManualTask, float, bool]] = []
        self._next_path = 0.0
        self.steps = 0
        self._record_path()

    # -- the port ---------------------------------------------------------------------

    def frame(self) -> RGBDFrame | None:
        """The newest frame; renders a new one when a camera period has passed."""
        now = self.clock.now()
        if self._frame is None or now - self._frame.stamp >= self.render_period - 1e-9:
            self._frame = self.camera.capture(self.base.true, self.base.believed, now)
        return self._frame

    def base_pose(self) -> Pose2D:
        """The robot's own estimate of ``base_link`` in ``map`` (drifts; never the truth)."""
        return self.base.believed

    def navigate(self, goal: Pose2D) -> ManualTask:
        """Start walking to ``goal``; pre-empts a running goal."""
        if self._nav is not None and not self._nav.status().done:
            self._nav.finish(TaskStatus.CANCELLED, code=2, message="preempted")
        task = ManualTask(on_cancel=self._cancel_nav)
        self._nav = task
        if not all(math.isfinite(v) for v in (goal.x, goal.y, goal.yaw)):
            task.finish(TaskStatus.FAILED, code=3, message=f"invalid goal {goal}")
            self.base.set_goal(None)
            return task
        self.base.set_goal(goal)
        self.scoring.goals.append((goal.x, goal.y, goal.yaw))
        distance = self.base.remaining()
        m = self.profile.motion
        self._nav_deadline = self.clock.now() + 3.0 * distance / min(m.max_speed, m.max_lateral_speed) + 3.0 * math.pi / m.max_turn_rate + 10.0
        task.set_active(distance_remaining=distance)
        return task

    def prune(self, vine: PruneRequest) -> ManualTask:
        """Mark the vine's arrival pruned (scored now if never reached), then run the cycle on simulated time."""
        self.scoring.prune(self.clock.now(), vine, self.base.true, self.base.believed)
        spec = self.profile.pruning
        task = ManualTask(on_cancel=self._cancel_prune)
        task.set_active(phase="pruning", vine_id=vine.vine_id)
        fails = bool(self._arm_rng.random() < spec.failure_probability)
        self._prunes.append((task, self.clock.now() + spec.duration, fails))
        if spec.duration == 0:
            self._finish_prunes()
        return task

    def halt(self) -> None:
        """Cancel every running task and stand still."""
        if self._nav is not None:
            self._nav.cancel()
        for task, _, _ in list(self._prunes):
            task.cancel()

    def advance(self, dt: float) -> None:
        """Move simulated time forward by ``dt`` seconds in steps of at most ``step_dt``."""
        n = max(1, math.ceil(dt / self.step_dt - 1e-9))
        h = dt / n
        for _ in range(n):
            self._step(h)

    # -- ground truth and scoring ---------------------------------------------------------

    def true_pose(self) -> Pose2D:
        """Ground truth of ``base_link`` (scoring and tests only)."""
        return self.base.true

    def on_arrival(self, callback: Callable[[Arrival], None]) -> Callable[[], None]:
        """Call ``callback(arrival)`` on every scored arrival; returns an unsubscribe function."""
        return self.scoring.on_arrival(callback)

    def attach(self, operator: Any, events: EventSource) -> None:
        """Score each vine the mission reports reached (its ``reached`` event) at the true pose of that moment.

        Every scored arrival goes back into the run's events as a ``scored`` event (the
        ledger keeps its error, the report and viewers show it).
        """
        events.subscribe(self._on_event)
        self.scoring.on_arrival(lambda arrival: events.publish(Scored.from_data(self.clock.now(), "sim", arrival.to_dict())))

    def _on_event(self, event: Any) -> None:
        if isinstance(event, Reached):
            request = PruneRequest(int(event.vine_id), float(event.x), float(event.y))
            self.scoring.arrive(self.clock.now(), request, self.base.true, self.base.believed)

    def score(self) -> ScoreReport:
        """The ground-truth score of the run so far."""
        return self.scoring.report(self.clock.now())

    def place(self, pose: Pose2D) -> None:
        """Stand the robot at ``pose`` (truth and estimate), with no goal, and let one
        camera period pass so the next ``frame()`` renders from there (dataset export)."""
        self.base.set_goal(None)
        self.base.true = self.base.believed = pose
        self.clock.t += self.render_period

    def close(self) -> None:
        """Release the pybullet client."""
        self.world.close()

    # -- internals ----------------------------------------------------------------------

    def _cancel_nav(self, task: ManualTask) -> None:
        if task is self._nav:
            self.base.set_goal(None)
        task.finish(TaskStatus.CANCELLED, code=0, message="cancelled")

    def _cancel_prune(self, task: ManualTask) -> None:
        self._prunes = [p for p in self._prunes if p[0] is not task]
        task.finish(TaskStatus.CANCELLED, code=0, message="cancelled")

    def _finish_prunes(self) -> None:
        now = self.clock.now()
        for entry in list(self._prunes):
            task, end, fails = entry
            if now >= end - 1e-9:
                self._prunes.remove(entry)
                if fails:
                    task.finish(TaskStatus.FAILED, code=1, message="pruning failed: the cut did not complete")
                else:
                    task.finish(TaskStatus.SUCCEEDED, code=0, message="pruned")

    def _record_path(self) -> None:
        if self.clock.now() >= self._next_path - 1e-9:
            t, b = self.base.true, self.base.believed
            self.scoring.true_path.append((t.x, t.y))
            self.scoring.believed_path.append((b.x, b.y))
            self._next_path = self.clock.now() + _PATH_PERIOD

    def _step(self, h: float) -> None:
        arrived = self.base.step(h)
        self.clock.t += h
        self.steps += 1
        nav = self._nav
        if nav is not None and not nav.status().done:
            if arrived:
                b = self.base.believed
                nav.finish(TaskStatus.SUCCEEDED, code=0, message="arrived", pose=(b.x, b.y, b.yaw))
            elif self.clock.now() > self._nav_deadline:
                self.base.set_goal(None)
                nav.finish(TaskStatus.FAILED, code=1, message="goal not reached in time")
            else:
                nav.set_active(distance_remaining=self.base.remaining())
        self._finish_prunes()
        self._record_path()
