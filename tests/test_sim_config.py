"""Scenario and robot-profile files: every shipped file loads, bad files give positioned errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from vinum_bt.errors import VinumError
from vinum_bt.robot.profile import load_profile
from vinum_bt.robot.sim.layout import make_layout
from vinum_bt.robot.sim.scenario import load_scenario

REPO = Path(__file__).resolve().parent.parent
FIX = Path(__file__).parent / "fixtures" / "sim"
SCENARIOS = sorted((REPO / "config" / "scenarios").glob("*.yaml"))


def test_every_required_scenario_ships() -> None:
    names = {p.stem for p in SCENARIOS}
    assert {"default_row", "lab_red_balls", "missing_vines", "false_positives", "fog", "curved_row", "two_rows"} <= names


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_load_and_start_beside_the_row(path: Path) -> None:
    sc = load_scenario(path)
    layout = make_layout(sc, seed=0)
    assert layout.targets, "a scenario must have something to approach"
    # the start looks down the row with the targets on the arm (left) side
    first = min(layout.targets, key=lambda t: math.hypot(t.x - sc.start.x, t.y - sc.start.y))
    heading = (math.cos(sc.start.yaw), math.sin(sc.start.yaw))
    lateral = -heading[1] * (first.x - sc.start.x) + heading[0] * (first.y - sc.start.y)
    forward = heading[0] * (first.x - sc.start.x) + heading[1] * (first.y - sc.start.y)
    assert lateral > 0 and forward > 0


def test_layout_counts_and_missing_vines() -> None:
    assert len(make_layout(load_scenario(REPO / "config/scenarios/default_row.yaml")).targets) == 8
    missing = make_layout(load_scenario(REPO / "config/scenarios/missing_vines.yaml"))
    assert len(missing.targets) == 7
    assert {i for _, i in missing.missing} == {2, 5, 6}
    two = make_layout(load_scenario(REPO / "config/scenarios/two_rows.yaml"))
    assert len(two.targets) == 16
    rows = {t.row: [] for t in two.targets}
    for t in two.targets:
        rows[t.row].append(t.y)
    assert abs(sum(rows[1]) / len(rows[1]) - sum(rows[0]) / len(rows[0]) - 2.2) < 0.05


def test_curved_row_lies_on_an_arc() -> None:
    sc = load_scenario(REPO / "config/scenarios/curved_row.yaml")
    layout = make_layout(sc)
    k = sc.rows.curvature
    centre = (0.0, 1.0 / k)  # origin (0, 0), heading 0: the arc's centre is 1/k to the left
    for t in layout.targets:
        assert abs(math.hypot(t.x - centre[0], t.y - centre[1]) - 1.0 / k) < 0.1  # jitter 2 cm
    assert layout.targets[-1].tangent[1] > 0.5  # the row has turned left


def test_same_seed_same_vineyard_other_seed_other_jitter() -> None:
    sc = load_scenario(REPO / "config/scenarios/default_row.yaml")
    a, b, c = make_layout(sc, 1), make_layout(sc, 1), make_layout(sc, 2)
    assert [t.xy for t in a.targets] == [t.xy for t in b.targets]
    assert [t.xy for t in a.targets] != [t.xy for t in c.targets]


def test_lab_scenario_has_five_red_balls_about_80cm_apart() -> None:
    layout = make_layout(load_scenario(REPO / "config/scenarios/lab_red_balls.yaml"))
    assert [t.kind for t in layout.targets] == ["ball"] * 5
    assert all(t.colour == (200, 30, 30) for t in layout.targets)
    gaps = [math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(layout.targets, layout.targets[1:])]
    assert all(0.65 < g < 0.95 for g in gaps)


def test_bad_scenario_reports_every_problem_with_its_position() -> None:
    with pytest.raises(VinumError) as info:
        load_scenario(FIX / "bad_scenario.yaml")
    lines = [d.format() for d in info.value.diagnostics]
    text = "\n".join(lines)
    path = str(FIX / "bad_scenario.yaml")
    assert f"{path}:2:10:" in text and "targets must be one of trunk, ball" in text and "did you mean 'trunk'" in text
    assert f"{path}:4:10:" in text and "rows.count must be >= 1" in text
    assert f"{path}:6:17:" in text and "rows.vine_spacing must be >= 0.2" in text
    assert "beyond the row's 8 vines" in text
    assert f"{path}:8:3:" in text and "unknown key 'rows.origni'" in text and "did you mean 'origin'" in text
    assert f"{path}:10:21:" in text and "trunk.colour[2] must be <= 255" in text
    assert f"{path}:11:8:" in text and "start must be a list of 3 numbers" in text


def test_scenario_without_rows_is_a_positioned_error() -> None:
    with pytest.raises(VinumError, match=r"no_rows.yaml:1:1: error: missing section 'rows'"):
        load_scenario(FIX / "no_rows.yaml")


def test_unknown_scenario_name_suggests_the_builtins() -> None:
    with pytest.raises(VinumError, match="default_row"):
        load_scenario("default_rwo")


@pytest.mark.parametrize("name", ["hyqreal", "aliengo"])
def test_shipped_profiles_load(name: str) -> None:
    prof = load_profile(REPO / "config" / "robots" / f"{name}.yaml")
    assert prof.name == name
    assert prof.approach_offset > 0 and prof.arm_side == "left"
    assert prof.camera.model == {"hyqreal": "ZED", "aliengo": "D435"}[name]
    assert prof.camera.depth_max > prof.camera.depth_min > 0
    assert prof.body.kind == {"hyqreal": "box", "aliengo": "urdf"}[name]
    if name == "hyqreal":
        assert prof.body.size[0] == pytest.approx(1.3) and prof.body.mass == pytest.approx(140.0)


def test_bad_profile_reports_every_problem_with_its_position() -> None:
    with pytest.raises(VinumError) as info:
        load_profile(FIX / "bad_profile.yaml")
    text = "\n".join(d.format() for d in info.value.diagnostics)
    path = str(FIX / "bad_profile.yaml")
    assert f"{path}:6:15:" in text and "camera.resolution must be a list of 2 numbers" in text
    assert f"{path}:7:16:" in text and "camera.depth_range must be [min, max] with max > min" in text
    assert "camera.noise.sigma_at_1m must be >= 0," in text
    assert f"{path}:10:3:" in text and "unknown key 'motion.max_sped'" in text and "did you mean 'max_speed'" in text
    assert f"{path}:12:16:" in text and "errors.scale_sigma must be a number" in text
