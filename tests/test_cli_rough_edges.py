"""The rough edges a new user hits: help texts, hints that name the right flag, a tree that
picks its own world, --set errors at the --set, built-in subtrees by name, no hard wrap, the
terminal view paced in real time like every live view."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from fixtures.viz.trial import run_trial

from vinum_bt.cli import main
from vinum_bt.runner.log import JsonlRecorder
from vinum_bt.viz.dashboard import Dashboard

REPO = Path(__file__).resolve().parent.parent


def _vinum(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "80"}
    return subprocess.run([sys.executable, "-m", "vinum_bt", *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout)


def _description(help_text: str) -> str:
    """The paragraph(s) argparse prints between the usage and the argument lists."""
    body = help_text.split("\n\n", 1)[1]
    return body.split("positional arguments:")[0].split("options:")[0].strip()


@pytest.mark.slow
@pytest.mark.parametrize("command", ["validate", "show", "convert", "ledger", "report", "replay", "sim"])
def test_every_command_says_what_it_does(command: str) -> None:
    proc = _vinum(command, "--help")
    assert proc.returncode == 0
    assert len(_description(proc.stdout)) > 60, proc.stdout


@pytest.mark.slow
def test_report_and_replay_each_have_their_own_description() -> None:
    report, replay = _description(_vinum("report", "--help").stdout), _description(_vinum("replay", "--help").stdout)
    assert report != replay
    assert "serves the web\ndashboard" in replay and "dashboard on the log" not in report
    assert report.startswith("Write the HTML report")


@pytest.mark.slow
def test_sim_help_keeps_its_examples_on_their_own_lines() -> None:
    text = _vinum("sim", "--help").stdout
    for example in ("vinum sim export-dataset --scenario default_row --images 200 out/dataset/", "vinum sim show --scenario curved_row -o top.png [--frame frame.png]"):
        assert any(line.strip() == example for line in text.splitlines()), text


def test_replay_on_a_busy_port_names_replays_own_flag(tmp_path: Path, capsys) -> None:
    log = tmp_path / "trial.jsonl"
    recorder = JsonlRecorder(log, {})
    run_trial(recorder)
    recorder.close()
    busy = Dashboard(port=0).start()
    try:
        assert main(["replay", str(log), "--port", str(busy.port)]) == 2
    finally:
        busy.stop()
    err = capsys.readouterr().err
    assert f"cannot serve the dashboard on 127.0.0.1:{busy.port}" in err
    assert "--port PORT" in err and "--dashboard" not in err


@pytest.mark.slow
def test_the_lab_tree_runs_in_the_labs_world_by_itself(tmp_path: Path) -> None:
    text = (REPO / "trees" / "lab_red_balls.yaml").read_text()
    assert "--robot aliengo" not in text
    proc = _vinum("run", "lab_red_balls", "--view", "none", "--max-time", "2", "--out", str(tmp_path / "out"))
    assert proc.returncode == 1, proc.stderr  # the time limit, not a bad-input error
    score = json.loads((tmp_path / "out" / "score.json").read_text())
    assert (score["scenario"], score["profile"]) == ("lab_red_balls", "aliengo")
    proc = _vinum("run", "lab_red_balls", "--view", "none", "--max-time", "2", "--scenario", "default_row", "--out", str(tmp_path / "other"))
    assert json.loads((tmp_path / "other" / "score.json").read_text())["scenario"] == "default_row"  # the flag still wins


def test_a_bad_default_in_a_tree_is_positioned(tmp_path: Path, capsys) -> None:
    tree = tmp_path / "mine.yaml"
    tree.write_text("imports: [row_mission]\ndefaults: {scenery: lab_red_balls}\ntree:\n  subtree: {id: row_mission}\n")
    assert main(["validate", str(tree)]) == 2
    err = capsys.readouterr().err
    assert f"{tree}:2:12: error: unknown default 'scenery'" in err and "scenario" in err


def test_a_set_typo_is_reported_at_the_set_argument(capsys) -> None:
    assert main(["validate", "vineyard_row", "--set", "autonomy=supervized"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("--set autonomy=supervized: error: port 'autonomy' of AwaitConfirmation takes one of full, supervised")
    assert "did you mean 'supervised'" in err and "approach_and_prune.yaml:" in err  # where it would have gone, as a note


def test_a_users_tree_imports_the_built_in_subtrees_by_name(tmp_path: Path, capsys) -> None:
    tree = tmp_path / "elsewhere" / "my_row.yaml"
    tree.parent.mkdir()
    tree.write_text("name: my_row\nimports: [row_mission]\nparams: {segmenter: bark}\ntree:\n  subtree: {id: row_mission, name: MyRow}\n")
    assert main(["validate", str(tree)]) == 0, capsys.readouterr().err
    assert "OK" in capsys.readouterr().out
    tree.write_text("imports: [row_misson]\ntree:\n  subtree: {id: row_mission}\n")
    assert main(["validate", str(tree)]) == 2
    err = capsys.readouterr().err
    assert f"{tree}:1:" in err and "no built-in subtree file 'row_misson'" in err and "row_mission" in err


@pytest.mark.slow
def test_plain_output_is_not_wrapped_when_piped_and_has_no_pybullet_noise(tmp_path: Path) -> None:
    proc = _vinum("run", "--view", "plain", "--max-time", "5", "--out", str(tmp_path / "out"))
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("tree 'vineyard_row'"), lines[:3]  # nothing of pybullet's before it
    assert not any("pybullet build time" in line or line.startswith("argv[0]") for line in lines + proc.stderr.splitlines())
    events = [line for line in lines if re.match(r"\[\s*\d+\.\d\d\] ", line)]
    assert max(len(line) for line in events) > 80  # long lines stay whole...
    assert all(re.match(r"\[\s*\d+\.\d\d\] |tree |vineyard_row: |report: |[a-z]", line) for line in lines)  # ...no wrapped stubs


def _pace_of_a_run(tmp_path: Path, *args: str, terminal: bool = False) -> float | None:
    """The pace ``vinum run ARGS`` resolved (its event log's header: mission seconds per wall second, None: flat out)."""
    out = tmp_path / "-".join(args or ("default",)).replace("-", "") / "out"
    command = [sys.executable, "-m", "vinum_bt", "run", *args, "--max-time", "1", "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    if terminal:  # stdout on a pseudo-terminal, drained as the run draws
        import pty
        import threading

        master, slave = pty.openpty()
        proc = subprocess.Popen(command, cwd=REPO, env=env, stdin=subprocess.DEVNULL, stdout=slave, stderr=subprocess.PIPE)
        os.close(slave)

        def drain() -> None:
            try:
                while os.read(master, 65536):
                    pass
            except OSError:  # the run closed the terminal
                pass

        threading.Thread(target=drain, daemon=True).start()
        proc.wait(timeout=300)
        os.close(master)
    else:
        subprocess.run(command, cwd=REPO, env=env, capture_output=True, timeout=300)
    header = json.loads((out / "events.jsonl").read_text().splitlines()[0])
    return header["speed"]


@pytest.mark.slow
def test_the_terminal_view_runs_the_simulator_in_real_time_unless_speed_says_otherwise(tmp_path: Path) -> None:
    assert _pace_of_a_run(tmp_path, "--view", "tui") == 1.0  # a person watches the terminal view
    assert _pace_of_a_run(tmp_path, "--view", "auto", terminal=True) == 1.0  # the view a terminal gets by default
    assert _pace_of_a_run(tmp_path, "--view", "tui", "--speed", "4") == 4.0
    assert _pace_of_a_run(tmp_path, "--view", "tui", "--speed", "0") is None  # as fast as possible
    assert _pace_of_a_run(tmp_path, "--view", "plain") is None  # lines into a pipe: nobody is watching
    assert _pace_of_a_run(tmp_path, "--view", "none") is None
