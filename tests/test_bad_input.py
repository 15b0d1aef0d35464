"""Bad input everywhere: `vinum` run as a subprocess on a corpus of bad inputs.

Each case must exit with code 2, print one ``error:`` line per problem (naming what is
wrong and where), and never a traceback. The tree loader's fuzz test lives in
tests/test_tree_fuzz.py; this corpus covers every other door a user's input comes in by.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # a corpus of `vinum` subprocesses

ROOT = Path(__file__).resolve().parents[1]
FIELD = "tests/fixtures/field"
TREE_BAD = "tests/fixtures/tree/bad"

HAS_TORCH = importlib.util.find_spec("torch") is not None  # the detector extra

# (argv, [text each error line must contain, in order])
CORPUS: list[tuple[list[str], list[str]]] = [
    (["run", "trees/nope.yaml"], ["trees/nope.yaml", "not found"]),
    (["run", f"{TREE_BAD}/unknown_type.yaml"], [f"{TREE_BAD}/unknown_type.yaml:"]),
    (["run", f"{TREE_BAD}/syntax.yaml"], [f"{TREE_BAD}/syntax.yaml:"]),
    (["run", "--set", "nav_attempts"], ["--set", "name=value"]),
    (["run", "--set", "nope=3"], ["unknown param 'nope'"]),
    (["run", "--config", f"{FIELD}/bad_config.yaml"], [f"{FIELD}/bad_config.yaml:1:"]),
    (["run", "--scenario", f"{FIELD}/bad_yaml.yaml"], [f"{FIELD}/bad_yaml.yaml:"]),
    (["run", "--scenario", f"{FIELD}/bad_faults.yaml"], [f"{FIELD}/bad_faults.yaml:4:", "camera_stops"]),
    (["run", "--scenario", "no_such_scenario"], ["no_such_scenario"]),
    # every YAML door refuses nested aliases at once, with a position (not minutes of expansion)
    (["run", f"{TREE_BAD}/laughs.yaml"], [f"{TREE_BAD}/laughs.yaml:8:4:", "aliases expand to more than"]),
    (["run", "--scenario", f"{FIELD}/laughs.yaml"], [f"{FIELD}/laughs.yaml:7:4:", "aliases expand to more than"]),
    (["run", "--profile", f"{FIELD}/laughs.yaml"], [f"{FIELD}/laughs.yaml:7:4:", "aliases expand to more than"]),
    (["run", "--config", f"{FIELD}/laughs.yaml"], [f"{FIELD}/laughs.yaml:7:4:", "aliases expand to more than"]),
    (["sweep", f"{FIELD}/laughs.yaml"], [f"{FIELD}/laughs.yaml:7:4:", "aliases expand to more than"]),
    (
        ["detector", "predict", f"{FIELD}/tiny.png", "--segmenter", "red_balls", "--perception-config", f"{FIELD}/laughs.yaml", "-o", "unused.png"],
        [f"{FIELD}/laughs.yaml:7:4:", "aliases expand to more than"],
    ),
    (["run", f"{TREE_BAD}/unwritten_key.yaml"], [f"{TREE_BAD}/unwritten_key.yaml:6:47:", "no node writes it"]),
    (["run", "--profile", "tests/fixtures/sim/bad_profile.yaml"], ["bad_profile.yaml:6:", "bad_profile.yaml:7:", "bad_profile.yaml:8:", "bad_profile.yaml:10:"]),
    (["run", "--resume", f"{FIELD}/no_such_ledger.sqlite"], ["no ledger to resume"]),
    (["run", "--resume", f"{FIELD}/bad_ledger.sqlite"], ["bad_ledger.sqlite", "not a vinum ledger"]),
    (["run", "--ledger", "a.sqlite", "--resume", "b.sqlite"], ["--ledger and --resume"]),
    (["ledger", f"{FIELD}/bad_ledger.sqlite"], ["not a vinum ledger"]),
    (["ledger", f"{FIELD}/no_such_ledger.sqlite"], ["ledger not found"]),
    (["run", "--robot", "replay"], ["--bag"]),
    (["run", "--robot", "replay", "--bag", f"{FIELD}/bad_yaml.yaml"], ["cannot read bag"]),
    (["run", "--rate", "-1"], ["--rate", "must be positive"]),
    (["run", "--max-time", "soon"], ["--max-time", "not a number"]),
    (["run", "--robot", "moon"], ["--robot", "invalid choice"]),
    (["run", "--dashboard", "127.0.0.1:99999"], ["out of range"]),
    (["run", "--dashboard", "0.0.0.0:8765"], ["without a token"]),
    (
        ["detector", "predict", f"{FIELD}/tiny.png", "--checkpoint", f"{FIELD}/bad_checkpoint.pt", "-o", "unused.png"],
        ["bad_checkpoint.pt: error: cannot read checkpoint"] if HAS_TORCH else ["torch is not installed", "vinum_bt[detector]"],
    ),
]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    """Run the whole corpus at once (one process per case, in parallel)."""
    out = tmp_path_factory.mktemp("bad")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "ignore"}
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "vinum_bt", *argv] + (["--view", "none", "--out", str(out)] if argv[0] == "run" else []),
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for argv, _ in CORPUS
    ]
    return [(p.wait(timeout=120), *p.communicate()) for p in procs]


@pytest.mark.parametrize("case", range(len(CORPUS)), ids=[" ".join(argv) for argv, _ in CORPUS])
def test_bad_input_exits_2_with_one_clear_line_per_problem(outputs, case):
    code, stdout, stderr = outputs[case]
    expected = CORPUS[case][1]
    text = stdout + stderr
    assert "Traceback" not in text, text
    assert code == 2, text
    errors = [line for line in stderr.splitlines() if "error:" in line]
    lines_needed = len([e for e in expected if e.endswith(":")]) or 1
    assert len(errors) >= lines_needed, stderr
    usage = [line for line in stderr.splitlines() if line.startswith("usage:") or line.startswith(" ")]
    banner = [line for line in stderr.splitlines() if line.startswith("pybullet build time:")]  # pybullet's C banner at import
    strays = [line for line in stderr.splitlines() if line.strip() and line not in errors + usage + banner]
    assert not strays, stderr  # nothing but one line per problem (after argparse's usage)
    for needle in expected:
        assert needle in stderr, f"{needle!r} not in {stderr!r}"
