"""Fuzzing every input kind through `vinum`'s main(): hypothesis puts bad values (NaN,
infinities, negative, zero, huge, wrong types, unicode, huge strings) into each field
of a scenario, a profile, a perception config, a ROS 2 params file, a --config file,
a --set argument, the command-line numbers, a ledger, a trial log and a COCO file.

Whatever the value: exit 2, every stderr line a positioned ``error:`` line (exactly one
for a scalar field), no traceback, refused within a time bound, nothing built or
written (a refused ledger is byte for byte unchanged). CI-sized: a few examples per
kind, all in-process.
"""

from __future__ import annotations

import json
import math
import sqlite3
import tempfile
import time
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vinum_bt.cli import main
from vinum_bt.mission.ledger import Ledger
from vinum_bt.types import VineStatus

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = yaml.safe_load((ROOT / "config/scenarios/default_row.yaml").read_text())
PROFILE = yaml.safe_load((ROOT / "config/robots/hyqreal.yaml").read_text())
PERCEPTION = yaml.safe_load((ROOT / "config/perception.yaml").read_text())
ROS2 = yaml.safe_load((ROOT / "config/ros2/hyqreal.yaml").read_text())
TINY = ROOT / "tests/fixtures/field/tiny.png"
_DIR = Path(tempfile.mkdtemp(prefix="vinum_inputs_fuzz_"))

FUZZ = settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

WRONG_TYPES = st.one_of(
    st.booleans(),
    st.none(),
    st.text(max_size=8).filter(lambda s: not _looks_numeric(s)),
    st.text(alphabet="\u00e9\u2603\U0001f347\u202e\x00", min_size=1, max_size=6),
    st.just("x" * 100_000),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def bad_number(low: float, high: float, *, integer: bool = False, positive: bool = False) -> st.SearchStrategy:
    """Values a number field in [low, high] (``positive``: in (0, high]) must refuse."""
    outside = st.one_of(
        st.floats(max_value=low, exclude_max=not positive, allow_nan=False, allow_infinity=False),
        st.floats(min_value=high, exclude_min=True, allow_nan=False, allow_infinity=False),
        st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 10**30, -(10**30)]),
    )
    if integer:
        outside = outside | st.floats(min_value=max(low, -1e6), max_value=min(high, 1e6)).filter(lambda v: not float(v).is_integer())
    return outside | WRONG_TYPES


def _run(argv: list[str], *, scalar: bool = True, seconds: float = 15.0) -> list[str]:
    """main(argv) must refuse: exit 2, positioned error lines only, no traceback, fast."""
    import contextlib
    import io

    err = io.StringIO()
    started = time.monotonic()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    elapsed = time.monotonic() - started
    text = err.getvalue()
    lines = [line for line in text.splitlines() if line.strip()]
    assert "Traceback" not in text, text[-2000:]
    assert code == 2, (code, text[-2000:])
    assert lines and all("error:" in line for line in lines), text[-2000:]
    if scalar:
        assert len(lines) == 1, text[-2000:]
    assert elapsed < seconds, f"took {elapsed:.1f} s"
    return lines


def _write(name: str, data: object) -> Path:
    path = _DIR / name
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    return path


def _with(base: dict, dotted: str, value: object) -> dict:
    data = json.loads(json.dumps(base))
    *path, last = dotted.split(".")
    node = data
    for key in path:
        node = node.setdefault(key, {})
    node[last] = value
    return data


RUN = ["run", "--view", "none", "--max-time", "1", "--out", str(_DIR / "out")]

SCENARIO_FIELDS = {
    "rows.vines": bad_number(1, 500, integer=True),
    "rows.count": bad_number(1, 50, integer=True),
    "rows.vine_spacing": bad_number(0.2, 5.0),
    "rows.heading": bad_number(-math.tau, math.tau),
    "clutter.count": bad_number(0, 1000, integer=True),
    "weather.fog.density": bad_number(0.0, 10.0),
}


@FUZZ
@given(field=st.sampled_from(sorted(SCENARIO_FIELDS)), data=st.data())
def test_scenario_fields(field: str, data: st.DataObject) -> None:
    value = data.draw(SCENARIO_FIELDS[field])
    _run([*RUN, "--scenario", str(_write("scenario.yaml", _with(SCENARIO, field, value)))])
    assert not (_DIR / "out").exists()


@FUZZ
@given(value=bad_number(-1e4, 1e4) | st.lists(bad_number(-1e4, 1e4), min_size=4, max_size=4))
def test_fault_region(value: object) -> None:
    scenario = _with(SCENARIO, "faults", [{"kind": "fog", "region": value if isinstance(value, list) else [value, 0, 1, 1]}])
    _run([*RUN, "--scenario", str(_write("faults.yaml", scenario))], scalar=False)


PROFILE_FIELDS = {
    "camera.fps": bad_number(0.0, 1000.0, positive=True),
    "camera.intrinsics.fx": bad_number(0.0, 1e5, positive=True),
    "motion.max_speed": bad_number(0.0, 5.0, positive=True),
    "approach.offset_d": bad_number(0.0, 5.0, positive=True),
    "pruning.duration": bad_number(0.0, 3600.0),
}


@FUZZ
@given(field=st.sampled_from(sorted(PROFILE_FIELDS)), data=st.data())
def test_profile_fields(field: str, data: st.DataObject) -> None:
    value = data.draw(PROFILE_FIELDS[field])
    _run([*RUN, "--profile", str(_write("profile.yaml", _with(PROFILE, field, value)))])


@FUZZ
@given(side=bad_number(8, 4096, integer=True))
def test_camera_resolution(side: object) -> None:
    _run([*RUN, "--profile", str(_write("profile.yaml", _with(PROFILE, "camera.resolution", [side, 376])))])


@FUZZ
@given(field=st.sampled_from(["segmenters.bark.open_px", "segmenters.bark.min_area_px", "trunk_point.band"]), data=st.data())
def test_perception_fields(field: str, data: st.DataObject) -> None:
    limits = {"segmenters.bark.open_px": (0, 101, True), "segmenters.bark.min_area_px": (1, 4096 * 4096, True), "trunk_point.band": (0.0, 1.0, False)}
    low, high, integer = limits[field]
    value = data.draw(bad_number(low, high, integer=integer, positive=field == "trunk_point.band"))
    config = _write("perception.yaml", _with(PERCEPTION, field, value))
    _run(["detector", "predict", str(TINY), "--segmenter", "bark", "--perception-config", str(config), "-o", str(_DIR / "o.png")])


@FUZZ
@given(field=st.sampled_from(["camera.sync_slop", "qos_depth", "navigation.server_timeout"]), data=st.data())
def test_ros2_params(field: str, data: st.DataObject) -> None:
    low, high, integer = {"camera.sync_slop": (0.0, 10.0, False), "qos_depth": (1, 10_000, True), "navigation.server_timeout": (0.0, 3600.0, False)}[field]
    value = data.draw(bad_number(low, high, integer=integer, positive=not integer).filter(lambda v: not isinstance(v, dict)))  # a mapping is a section
    params = _with(ROS2, f"/**.ros__parameters.{field}", value)
    _run(["detect", "--bag", str(_DIR / "no.mcap"), "--ros-params", str(_write("ros2.yaml", params))])


TREE_PARAMS = {"nav_attempts": (1, 1000, True), "prune_attempts": (1, 1000, True), "confirm_timeout": (0.0, 1e6, False), "camera_max_age": (0.0, 1e6, False)}


@FUZZ
@given(name=st.sampled_from(sorted(TREE_PARAMS)), data=st.data())
def test_config_file_params(name: str, data: st.DataObject) -> None:
    low, high, integer = TREE_PARAMS[name]
    value = data.draw(bad_number(low, high, integer=integer, positive=name == "camera_max_age").filter(lambda v: not isinstance(v, (list, dict))))
    config = _write("config.yaml", {name: value})
    (line,) = _run(["validate", "vineyard_row", "--config", str(config)])
    assert line.startswith(f"{config}:1:")  # at the value the user wrote, not in a subtree file


@FUZZ
@given(name=st.sampled_from(sorted(TREE_PARAMS)), data=st.data())
def test_set_arguments(name: str, data: st.DataObject) -> None:
    low, high, integer = TREE_PARAMS[name]
    value = data.draw(bad_number(low, high, integer=integer, positive=name == "camera_max_age").filter(lambda v: not isinstance(v, (list, dict, type(None)))))
    text = yaml.safe_dump(value, allow_unicode=True, width=10**9).removesuffix("\n...\n").strip() if not isinstance(value, str) else value
    (line,) = _run(["validate", "vineyard_row", "--set", f"{name}={text}"])
    assert line.startswith("--set ")


@FUZZ
@given(flag=st.sampled_from(["--rate", "--max-time", "--seed"]), value=st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e9", "1e400", "9" * 5000, "\u2603", "", "0x10"]))
def test_command_line_numbers(flag: str, value: str) -> None:
    if (flag, value) in {("--seed", "0")}:
        return  # a valid seed
    _run([*RUN, flag, value])


@FUZZ
@given(
    column=st.sampled_from(["status", "x", "y"]),
    value=st.one_of(st.text(max_size=20), st.binary(max_size=8), st.floats(allow_nan=False), st.integers(min_value=10**8, max_value=2**63 - 1)),
)
def test_a_damaged_ledger_is_refused_unchanged(column: str, value: object) -> None:
    path = _DIR / "row.sqlite"
    path.unlink(missing_ok=True)
    ledger = Ledger.open(path, tree="vineyard_row", profile="hyqreal", row="scenario default_row")
    ledger.record(ledger.add_vine(1.0, 0.5, t=1.0).id, VineStatus.PRUNED, t=2.0)
    ledger.close()
    if column == "status" and value in {s.value for s in VineStatus}:
        return
    if column != "status" and isinstance(value, (int, float)) and math.isfinite(value) and abs(value) <= 1e7:
        return  # a real position
    with sqlite3.connect(path) as db:
        db.execute(f"UPDATE vines SET {column}=?", (value,))
    db.close()
    before = path.read_bytes()
    _run([*RUN, "--resume", str(path)])
    _run(["ledger", str(path)])
    assert path.read_bytes() == before


@FUZZ
@given(data=st.binary(min_size=1, max_size=2000) | st.text(max_size=200).map(str.encode))
def test_trial_log_bytes(data: bytes) -> None:
    path = _DIR / "trial.jsonl"
    path.write_bytes(data)
    _run(["report", str(path), "-o", str(_DIR / "r.html")])


@FUZZ
@given(
    field=st.sampled_from(["bbox", "category_id", "image_id", "segmentation"]),
    value=WRONG_TYPES | st.sampled_from([[0, 0, -1, 5], [math.nan, 0, 1, 1], 99, {"size": [1, 1], "counts": "zz"}]),
)
def test_coco_annotation_fields(field: str, value: object) -> None:
    import cv2
    import numpy as np

    folder = _DIR / "coco"
    folder.mkdir(exist_ok=True)
    cv2.imwrite(str(folder / "a.png"), np.full((40, 60, 3), 90, np.uint8))
    ann = {"id": 1, "image_id": 7, "category_id": 1, "segmentation": [[10, 5, 20, 5, 20, 35, 10, 35]], "bbox": [10, 5, 10, 30], "area": 300, "iscrowd": 0, field: value}
    if (field == "segmentation" and not value) or (field == "bbox" and value is None):
        return  # an annotation without a mask is skipped, as pycocotools does; the box comes from the mask
    data = {"images": [{"id": 7, "file_name": "a.png", "width": 60, "height": 40}], "categories": [{"id": 1, "name": "trunk"}], "annotations": [ann]}
    (folder / "annotations.json").write_text(json.dumps(data))
    from vinum_bt.errors import VinumError
    from vinum_bt.perception.coco import CocoInstances

    try:
        CocoInstances(folder)[0]
    except VinumError as exc:
        assert all(str(d.where).startswith(str(folder)) for d in exc.diagnostics)
    else:
        raise AssertionError(f"accepted {field}={value!r}")
