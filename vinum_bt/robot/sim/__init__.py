"""The simulated vineyard: the default robot of every whole-mission test and of ``vinum run``.

A pybullet world in DIRECT mode built from a scenario (``config/scenarios``), a robot
profile (``config/robots``) giving the body, the RGB-D camera and its faults, the
kinematic base with its error model, and ground-truth scoring. See docs/simulator.md.

    robot = make_sim_robot("default_row", "hyqreal", seed=3)
    frame = robot.frame()              # RGBDFrame from the camera
    task = robot.navigate(goal)        # poll task.status() while calling robot.advance(dt)
    print(robot.score().table())
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vinum_bt.errors import VinumError
from vinum_bt.robot.profile import RobotProfile, load_profile
from vinum_bt.robot.sim.robot import SimClock, SimRobot
from vinum_bt.robot.sim.scenario import Scenario, load_scenario
from vinum_bt.robot.sim.scoring import Arrival, ScoreReport

__all__ = ["make_sim_robot", "build_sim_robot", "SimRobot", "SimClock", "Scenario", "load_scenario", "ScoreReport", "Arrival", "OVERRIDES"]

OVERRIDES = ("noise", "render_rate_hz", "step_dt", "start")


def make_sim_robot(scenario: str | Path = "default_row", profile: str | Path = "hyqreal", *, seed: int = 0, **overrides: Any) -> SimRobot:
    """Build a :class:`SimRobot` from a scenario and a profile (built-in names or paths).

    ``overrides`` are SimRobot options: ``noise`` (False: no random faults, no drift),
    ``render_rate_hz`` (the highest frame rate rendered, default the camera's ``fps``), ``step_dt`` (the
    base's integration step, default 0.05 s), ``start`` (a Pose2D instead of the
    scenario's start).
    """
    unknown = sorted(set(overrides) - set(OVERRIDES))
    if unknown:
        raise VinumError(f"unknown simulator option(s): {', '.join(unknown)}", hint=f"known options: {', '.join(OVERRIDES)}")
    return build_sim_robot(load_scenario(scenario), load_profile(profile), seed=seed, **overrides)


def build_sim_robot(scenario: Scenario, profile: RobotProfile, *, seed: int = 0, **overrides: Any) -> SimRobot:
    """:func:`make_sim_robot` from a loaded scenario and profile: wrapped in a
    :class:`~vinum_bt.robot.sim.faults.FaultyRobot` when the scenario lists faults."""
    robot = SimRobot(scenario, profile, seed=seed, **overrides)
    if scenario.faults:
        from vinum_bt.robot.sim.faults import FaultyRobot

        return FaultyRobot(robot, scenario.faults)  # type: ignore[return-value]
    return robot
