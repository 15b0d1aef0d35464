"""One simulated mission, scored: the function every whole-mission benchmark and sweep calls.

:func:`simulate_mission` loads a tree with the given params, runs it on the simulator
(a fresh :class:`~vinum_bt.robot.sim.SimRobot` per call) at 10 Hz until it ends or
``max_time`` mission seconds pass, and returns a :class:`MissionScore`: how the run
ended as the runner reports it (its reason and exit code), the paper's measure (the
first-visit arm-base arrival error of every true vine), the vines visited, skipped
and falsely approached, and the vines the mission itself suspects missing. It leaves no global state behind (the py_trees blackboard is
cleared before and after), so runs in one process do not influence each other.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["MissionScore", "simulate_mission"]


@dataclass(frozen=True)
class MissionScore:
    """The outcome and the paper's measure of one simulated run (metres, mission seconds)."""

    outcome: str  # the runner's reason: success, failure, timeout, interrupted
    exit_code: int  # the run's exit code, as the runner reports it
    errors_m: list[float]
    visited: int
    total: int
    skipped: int
    false_vines: int
    duration_s: float
    residuals_m: list[float]  # the closed loop's final measured residual per vine
    wall_s: float
    suspected_missing: int = 0  # vines the mission recorded as suspected missing (RowComplete)


def simulate_mission(
    tree: str | Path,
    scenario: str | Path,
    profile: str | Path,
    params: dict[str, Any],
    seed: int,
    *,
    max_time: float = 900.0,
    rate_hz: float = 10.0,
) -> MissionScore:
    """Run ``tree`` with ``params`` on the simulated ``scenario`` with ``profile`` and ``seed``; score it."""
    import py_trees

    from vinum_bt.events import Event, Residual, SuspectedMissing
    from vinum_bt.robot.sim import make_sim_robot
    from vinum_bt.runner.context import MissionContext
    from vinum_bt.runner.loop import Runner
    from vinum_bt.tree import build_tree, load_tree

    py_trees.blackboard.Blackboard.clear()
    started = time.perf_counter()
    robot = make_sim_robot(scenario, profile, seed=seed)
    try:
        context = MissionContext(robot=robot)
        residuals: list[float] = []
        missing: list[int] = []

        def on_event(e: Event) -> None:
            if isinstance(e, SuspectedMissing):
                missing.append(1)
            if isinstance(e, Residual) and e.measured:
                residuals.append(float(e.residual_m))

        context.events.subscribe(on_event)
        root = build_tree(load_tree(tree, params=params), context)
        result = Runner(root, context, rate_hz=rate_hz, max_time=max_time).run()
        score = robot.score()
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    return MissionScore(
        result.reason,
        result.exit_code,
        list(score.errors_m),
        score.visited,
        score.total_vines,
        len(score.skipped),
        score.false_vines,
        score.duration,
        residuals,
        time.perf_counter() - started,
        len(missing),
    )
