"""The one validation layer (vinum_bt/validate.py, docs/inputs.md) through `vinum`'s main().

Each malformed value must be refused before anything is built: exit 2, one positioned
line per problem (at the file line, or at the --set argument), no traceback, fast.
The cases are the ones a new user hit (NaN spacing, infinite heading, a 100 000-pixel
camera, a million vines, --rate inf, nav_attempts=-1 ...).
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from vinum_bt.cli import main
from vinum_bt.validate import check_number, number_hint

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = (ROOT / "config" / "scenarios" / "default_row.yaml").read_text()
PROFILE = (ROOT / "config" / "robots" / "hyqreal.yaml").read_text()
PERCEPTION = (ROOT / "config" / "perception.yaml").read_text()
ROS2 = (ROOT / "config" / "ros2" / "hyqreal.yaml").read_text()

# name: (base text, text to replace, replacement, expected (line, text) in the one error line)
FILE_CASES = {
    "vine_spacing_nan": (SCENARIO, "vine_spacing: 0.8", "vine_spacing: .nan", (9, "rows.vine_spacing must be a finite number")),
    "heading_inf": (SCENARIO, "heading: 0.0", "heading: .inf", (12, "rows.heading must be a finite number")),
    "vine_spacing_1e308": (SCENARIO, "vine_spacing: 0.8", "vine_spacing: 1.0e+308", (9, "rows.vine_spacing must be <= 5")),
    "million_vines": (SCENARIO, "vines: 8", "vines: 1000000", (8, "rows.vines must be <= 500")),
    "many_rows": (SCENARIO, "count: 1", "count: 100000", (7, "rows.count must be <= 50")),
    "clutter": (SCENARIO, "start:", "clutter: {count: 100000000}\nstart:", (22, "clutter.count must be <= 1000")),
    "fault_region": (SCENARIO, "start:", "faults: [{kind: fog, region: [1, 2]}]\nstart:", (22, "faults[0].region must be a list of 4 numbers")),
    "curvature_text": (SCENARIO, "heading: 0.0", "heading: 0.0\n  curvature: 1e6", (13, "write it as 1.0e+6")),
    "profile_ros2": (PROFILE, "name: hyqreal", "name: hyqreal\nros2: {colour_topic: x}", (4, "unknown key 'ros2'")),  # topics live in config/ros2
    "approach_typo": (PROFILE, "approach:", "aproach:", (5, "unknown key 'aproach' (hint: did you mean 'approach'?)")),
    "resolution": (PROFILE, "resolution: [672, 376]", "resolution: [100000, 376]", (17, "camera.resolution[0] must be <= 4096")),
    "open_px": (PERCEPTION, "open_px: 3", "open_px: 100000000", (19, "segmenters.bark.open_px must be <= 101")),
    "segmenter_typo": (PERCEPTION, "min_area_px: 150", "min_area: 150", (21, "unknown key 'segmenters.bark.min_area' (hint: did you mean 'min_area_px'?)")),
    "trunk_point_type": (PERCEPTION, "axis_correction: true", "axis_correction: yes please", (10, "trunk_point.axis_correction must be true or false")),
    "sync_slop": (ROS2, "sync_slop: 0.05", "sync_slop: -1", (24, "camera.sync_slop must be positive, got -1")),
    "qos_typo": (ROS2, "odom_qos: reliable", "odom_qos: relaible", (28, "odom_qos must be one of sensor_data, reliable, latched; got 'relaible' (hint: did you mean 'reliable'?)")),
    "ros2_key_typo": (ROS2, "tree_status_topic:", "tree_status_topik:", (42, "unknown key 'tree_status_topik' (hint: did you mean 'tree_status_topic'?)")),
}
KIND_FLAG = {id(SCENARIO): "--scenario", id(PROFILE): "--profile"}


def _vinum(argv: list[str], capsys) -> tuple[int, list[str]]:
    started = time.monotonic()
    code = main(argv)
    assert time.monotonic() - started < 30, "refusing bad input must be quick"
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return code, [line for line in captured.err.splitlines() if line.strip() and not line.startswith("pybullet build time")]


def _refused_in_one_line(argv: list[str], capsys) -> str:
    try:
        code, lines = _vinum(argv, capsys)
    except SystemExit as exc:  # argparse's refusal
        code, lines = exc.code, [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2, lines
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("name", sorted(FILE_CASES))
def test_a_bad_value_in_a_file_is_refused_at_its_line(name: str, tmp_path: Path, capsys) -> None:
    base, old, new, (line, needle) = FILE_CASES[name]
    assert old in base
    path = tmp_path / f"{name}.yaml"
    path.write_text(base.replace(old, new, 1))
    if base is PERCEPTION:
        argv = ["detector", "predict", str(ROOT / "tests/fixtures/field/tiny.png"), "--perception-config", str(path), "--segmenter", "bark", "-o", str(tmp_path / "o.png")]
    elif base is ROS2:  # the file names the bag's topics, so it is read before the bag is opened
        argv = ["detect", "--bag", str(tmp_path / "no.mcap"), "--ros-params", str(path)]
    else:
        argv = ["run", KIND_FLAG[id(base)], str(path), "--view", "none", "--out", str(tmp_path / "out")]
    text = _refused_in_one_line(argv, capsys)
    assert text.startswith(f"{path}:{line}:"), text
    assert needle in text
    assert not (tmp_path / "out").exists()  # refused before the run began


@pytest.mark.parametrize(
    "flags, base, old, new, where",
    [
        (["--perception-config"], PERCEPTION, "close_px: 5", "close_px: -5", "47:15: error: segmenters.red_balls.close_px must be >= 0, got -5"),
        (["--robot", "ros2", "--ros-params"], ROS2, "qos_depth: 10", "qos_depth: 1.5", "43:16: error: qos_depth must be a whole number, got 1.5"),
        (["--record", "t.mcap", "--record-raw", "--ros-params"], ROS2, "frames:", "frame:", "11:5: error: unknown key 'frame' (hint: did you mean 'frames'?)"),
    ],
)
def test_vinum_run_refuses_a_bad_perception_or_ros2_file_before_it_starts(flags: list[str], base: str, old: str, new: str, where: str, tmp_path: Path, capsys) -> None:
    path = tmp_path / "settings.yaml"
    path.write_text(base.replace(old, new, 1))
    text = _refused_in_one_line(["run", *flags, str(path), "--view", "none", "--out", str(tmp_path / "out")], capsys)
    assert text.startswith(f"{path}:{where}"), text
    assert not (tmp_path / "out").exists()  # refused before the run began


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--rate", "nan"], "--rate: must be a finite number"),
        (["--rate", "inf"], "--rate: must be a finite number"),
        (["--rate", "1e9"], "--rate: must be <= 1000"),
        (["--seed", "-1"], "--seed: must be >= 0"),
        (["--max-time", "nan"], "--max-time: must be a finite number"),
        (["--max-time", "inf"], "--max-time: must be a finite number"),
        (["--speed", "1e308"], "--speed: must be 0 (as fast as possible) or up to 1000"),
        (["--speed", "nan"], "--speed: must be 0 (as fast as possible) or up to 1000"),
    ],
)
def test_command_line_numbers_are_finite_and_in_range(argv: list[str], needle: str, capsys) -> None:
    assert needle in _refused_in_one_line(["run", *argv], capsys)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["detector", "predict", "x.png", "--score-threshold", "nan", "-o", "o.png"], "--score-threshold: must be a finite number"),
        (["detector", "train", "data", "--checkpoint-every", "-1"], "--checkpoint-every: must be >= 0"),
    ],
)
def test_detector_numbers_are_checked(argv: list[str], needle: str, capsys) -> None:
    assert needle in _refused_in_one_line(argv, capsys)


@pytest.mark.parametrize(
    "item, needle, used_in",
    [
        ("nav_attempts=-1", "'num_failures' of decorator 'retry' must be >= 1", "closed_loop.yaml"),
        ("prune_attempts=0", "'num_failures' of decorator 'retry' must be >= 1", "approach_and_prune.yaml"),
        ("confirm_timeout=-5", "port 'timeout' of AwaitConfirmation must be >= 0", "approach_and_prune.yaml"),
        ("confirm_timeout=.inf", "port 'timeout' of AwaitConfirmation takes float", "approach_and_prune.yaml"),
        ("camera_max_age=0", "port 'max_age' of CameraHealthy must be positive", "row_mission.yaml"),
    ],
)
def test_a_bad_set_value_is_reported_at_the_set_argument(item: str, needle: str, used_in: str, capsys) -> None:
    text = _refused_in_one_line(["validate", "vineyard_row", "--set", item], capsys)
    assert text.startswith(f"--set {item}: error:"), text
    assert needle in text and used_in in text  # where it is used, in the hint


def test_a_huge_set_value_is_refused_without_converting_it(capsys) -> None:
    text = _refused_in_one_line(["validate", "vineyard_row", "--set", "nav_attempts=" + "9" * 5000], capsys)
    assert "5000 characters long" in text


def test_config_file_refuses_an_unknown_key_like_set_does(tmp_path: Path, capsys) -> None:
    config = tmp_path / "config.yaml"
    config.write_text("nav_attempts: 2\nnav_atempts: 3\n")
    text = _refused_in_one_line(["validate", "vineyard_row", "--config", str(config)], capsys)
    assert text.startswith(f"{config}:2:1: error: unknown param 'nav_atempts'") and "did you mean 'nav_attempts'" in text


def test_config_file_value_is_reported_at_its_line(tmp_path: Path, capsys) -> None:
    config = tmp_path / "config.yaml"
    config.write_text("params:\n  nav_attempts: -1\n")
    text = _refused_in_one_line(["validate", "vineyard_row", "--config", str(config)], capsys)
    assert text.startswith(f"{config}:2:17: error:") and "must be >= 1" in text


def test_the_rule_itself() -> None:
    assert check_number(float("nan")) and check_number(float("inf")) and check_number(True)
    assert check_number(10**12, integer=True) and not check_number(10**11, integer=True)
    assert check_number(0, positive=True) and not check_number(1e-9, positive=True)
    assert number_hint("1e6") == "YAML reads 1e6 as text; write it as 1.0e+6"
    assert number_hint("six") == ""


def test_a_missing_urdf_is_reported_at_the_profile_line(tmp_path: Path, capsys) -> None:
    text = (ROOT / "config" / "robots" / "aliengo.yaml").read_text()
    assert "urdf: aliengo/aliengo.urdf" in text
    profile = tmp_path / "robot.yaml"
    profile.write_text(text.replace("urdf: aliengo/aliengo.urdf", "urdf: aliengo/nope.urdf"))
    line = _refused_in_one_line(["run", "--profile", str(profile), "--view", "none", "--out", str(tmp_path / "out")], capsys)
    assert line.startswith(f"{profile}:11:9: error: body.urdf names 'aliengo/nope.urdf'")


def test_every_shipped_perception_and_ros2_file_loads() -> None:
    from vinum_bt.perception.config import load_perception_config
    from vinum_bt.robot.ros2.config import SCHEMA, load_ros2_config

    perception = load_perception_config(ROOT / "config" / "perception.yaml")
    assert {"bark", "bark_robust", "red_balls", "maskrcnn"} <= set(perception.segmenters)
    ros2 = sorted((ROOT / "config" / "ros2").glob("*.yaml"))
    assert ros2
    for path in ros2:
        assert set(load_ros2_config(path).params) == set(SCHEMA), path
