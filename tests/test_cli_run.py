"""``vinum run`` as a user runs it: the main job's defaults, its outputs, Ctrl-C, bad values."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vinum_bt.cli import main
from vinum_bt.cli.run import parse_host_port
from vinum_bt.errors import VinumError

REPO = Path(__file__).resolve().parent.parent


def _vinum(*args: str, **kwargs) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "vinum_bt", *args], cwd=kwargs.pop("cwd", REPO), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _events(log: Path) -> list[dict]:
    return [json.loads(line) for line in log.read_text().splitlines() if line.strip()]


@pytest.mark.slow
def test_the_main_job_runs_the_paper_mission_and_ends_with_the_paper_measure(tmp_path) -> None:
    log = tmp_path / "trial.jsonl"
    proc = _vinum("run", "--view", "none", "--out", str(tmp_path / "out"), "--log", str(log))
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert "vineyard_row: SUCCESS" in out
    assert "arrival error mean" in out and "vines visited           8/8" in out
    for name in ("score.json", "score.png", "report.html", "report.json"):
        assert (tmp_path / "out" / name).is_file(), name
    score = json.loads((tmp_path / "out" / "score.json").read_text())
    assert score["profile"] == "hyqreal" and score["scenario"] == "default_row"
    events = _events(log)
    assert events[0]["kind"] == "header" and events[0]["tree"] == "vineyard_row"
    assert events[-1]["kind"] == "mission" and events[-1]["name"] == "run_ended"
    assert events[-1]["data"]["reason"] == "success"


@pytest.mark.slow
def test_ctrl_c_terminates_the_running_leaf_and_exits_130(tmp_path) -> None:
    log = tmp_path / "trial.jsonl"
    # real time (no --max-time pressure), so the mission is surely mid-row when interrupted
    proc = _vinum("run", "--view", "none", "--out", str(tmp_path / "out"), "--log", str(log))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        if log.is_file() and '"goal_sent"' in log.read_text():
            break
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail("the mission never sent a goal")
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, (out, err)
    assert "(interrupted)" in out and "Traceback" not in err
    ended = _events(log)[-1]
    assert ended["name"] == "run_ended" and ended["data"]["reason"] == "interrupted"
    assert ended["data"]["terminated"], "a leaf was running and must have been terminated"


def test_bad_values_are_one_line_errors_with_exit_2(capsys) -> None:
    assert main(["run", "no_such_tree"]) == 2
    err = capsys.readouterr().err
    assert "unknown tree 'no_such_tree'" in err and "Traceback" not in err
    assert main(["run", "--set", "nonsense"]) == 2
    assert capsys.readouterr().err.strip()
    with pytest.raises(SystemExit) as stop:
        main(["run", "--rate", "-3"])
    assert stop.value.code == 2


def test_dashboard_addresses_parse_or_explain() -> None:
    assert parse_host_port("127.0.0.1:9000") == ("127.0.0.1", 9000)
    assert parse_host_port(":9001") == ("127.0.0.1", 9001)
    assert parse_host_port("0.0.0.0") == ("0.0.0.0", 8765)
    with pytest.raises(VinumError, match="not a number"):
        parse_host_port("localhost:http")
    with pytest.raises(VinumError, match="out of range"):
        parse_host_port("localhost:70000")


def test_installed_command_finds_built_in_trees_from_any_folder(tmp_path) -> None:
    proc = _vinum("validate", "vineyard_row", cwd=tmp_path)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "vineyard_row" in out


BUGGY_LEAF = '''\
from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf


class Buggy(MissionLeaf):
    """A leaf with a bug: it raises on its second tick."""

    INPUT_PORTS = {"divisor": PortInformation(int, default_value=0)}
    OUTPUT_PORTS = {}

    def initialise(self):
        self.ticked = 0

    def update(self):
        self.ticked += 1
        if self.ticked == 2:
            return Status.SUCCESS if 1 / self.get_input("divisor") else Status.FAILURE
        return Status.RUNNING
'''


def test_a_leaf_that_raises_ends_the_run_with_exit_1_its_path_and_the_report(tmp_path, capsys) -> None:
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "buggy.py").write_text(BUGGY_LEAF)
    tree = tmp_path / "t.yaml"
    tree.write_text("tree:\n  sequence:\n    name: Root\n    children:\n      - Wait: {name: First, ports: {duration: 0.2}}\n      - Buggy: {name: Oops}\n")
    out, log = tmp_path / "out", tmp_path / "trial.jsonl"
    assert main(["run", str(tree), "--behaviours", str(tmp_path / "mine"), "--view", "none", "--out", str(out), "--log", str(log), "--max-time", "30"]) == 1
    stdout, stderr = capsys.readouterr()
    errors = [line for line in stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0].startswith("vinum: error: Root/Root.Oops: ZeroDivisionError: division by zero"), stderr
    assert "t: FAILURE (error)" in stdout
    report = json.loads((out / "report.json").read_text())
    assert report["extra"]["result"]["error"] == "Root/Root.Oops: ZeroDivisionError: division by zero"
    assert (out / "report.html").is_file()
    ended = _events(log)[-1]
    assert ended["name"] == "run_ended" and ended["data"]["reason"] == "error" and ended["data"]["error"].startswith("Root/Root.Oops:")


def test_a_required_input_nobody_writes_is_refused_before_the_run(tmp_path, capsys) -> None:
    tree = tmp_path / "t.yaml"
    tree.write_text("tree:\n  sequence:\n    name: Root\n    children:\n      - SetValue: {name: Copy, ports: {value: '{nobody}', output: '{copy}'}}\n")
    assert main(["run", str(tree), "--view", "none", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{tree}:5:47: error: port 'value' of SetValue reads {{nobody}}") and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_a_leaf_that_raises_when_built_is_one_positioned_line_before_the_robot_moves(tmp_path, capsys) -> None:
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "buggy.py").write_text(
        BUGGY_LEAF.replace(
            "    def initialise(self):", "    def __init__(self, name, context, **kwargs):\n        raise RuntimeError('no such device')\n\n    def initialise(self):"
        )
    )
    tree = tmp_path / "t.yaml"
    tree.write_text("tree:\n  sequence:\n    name: Root\n    children:\n      - Buggy: {name: Oops}\n")
    assert main(["run", str(tree), "--behaviours", str(tmp_path / "mine"), "--view", "none", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{tree}:5:9: error: cannot build Buggy 'Root.Oops': RuntimeError: no such device") and "Traceback" not in err
