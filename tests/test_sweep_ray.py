"""The same sweep on a Ray cluster (started here, on loopback, 2 CPUs) as on local processes.

Needs the cluster extra (``pip install '.[cluster]'``, which .ci/run installs).
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from sweep_helpers import SHORT, processes, read_rows, short_keys, start_sweep, wait_for

from vinum_bt.cli import main

pytestmark = pytest.mark.slow  # a local Ray cluster

pytest.importorskip("ray", reason="the Ray tests need the cluster extra: pip install '.[cluster]'")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster():
    """A one-node Ray cluster on 127.0.0.1 with 2 CPUs and its own auth token; yields (address, env)."""
    temp = tempfile.mkdtemp(prefix="vr", dir="/tmp")  # Ray's socket paths must stay short
    port = _free_port()
    env = {**os.environ, "RAY_AUTH_TOKEN": secrets.token_hex(16), "RAY_USAGE_STATS_ENABLED": "0"}
    log = open(Path(temp) / "head.log", "w")  # noqa: SIM115 - closed below
    head = subprocess.Popen(
        [
            str(Path(sys.executable).parent / "ray"),
            "start",
            "--head",
            "--block",
            "--node-ip-address",
            "127.0.0.1",
            "--port",
            str(port),
            "--num-cpus",
            "2",
            "--include-dashboard",
            "false",
            "--dashboard-port",
            str(_free_port()),
            "--dashboard-agent-listen-port",
            str(_free_port()),
            "--temp-dir",
            temp,
            "--disable-usage-stats",
        ],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        wait_for(lambda: "Ray runtime started" in (Path(temp) / "head.log").read_text() or head.poll() is not None, 120, "the Ray head")
        assert head.poll() is None, (Path(temp) / "head.log").read_text()
        yield f"127.0.0.1:{port}", env
    finally:
        head.send_signal(signal.SIGTERM)  # `ray start --block` stops every process it started
        try:
            head.wait(60)
        except subprocess.TimeoutExpired:
            head.kill()
        log.close()
        shutil.rmtree(temp, ignore_errors=True)


def test_local_processes_and_ray_give_identical_rows(cluster, tmp_path):
    address, env = cluster
    assert main(["sweep", str(SHORT), "--out", str(tmp_path / "local"), "--workers", "2", "--no-progress"]) == 0
    driver = start_sweep(tmp_path / "ray", "--ray", address, env=env)
    output = driver.communicate(timeout=300)[0]
    assert driver.returncode == 0, output
    local, ray = ({r.key: r for r in read_rows(tmp_path / name)} for name in ("local", "ray"))
    assert sorted(local) == sorted(ray) == sorted(short_keys())
    for key in local:
        assert ray[key].measure() == local[key].measure()
    assert all(r.outcome == "success" for r in ray.values())
    assert len({r.worker for r in ray.values()}) == 2, "two Ray workers shared the runs"


def test_a_ray_worker_killed_mid_sweep_loses_no_result(cluster, tmp_path):
    address, env = cluster
    out = tmp_path / "out"
    driver = start_sweep(out, "--ray", address, env=env)
    busy = wait_for(lambda: [pid for pid, _, cmd in processes() if cmd.startswith("ray::run_task")], 180, "a Ray worker in a run")
    os.kill(busy[0], signal.SIGKILL)
    output = driver.communicate(timeout=300)[0]
    assert driver.returncode == 0, output
    rows = read_rows(out)
    assert sorted(r.key for r in rows) == sorted(short_keys()), "every combination exactly once"
    assert all(r.outcome == "success" for r in rows), "Ray ran the lost task again"
    assert str(busy[0]) not in {r.worker.rsplit(":", 1)[1] for r in rows}


def test_an_address_where_no_cluster_answers_is_one_clear_error(tmp_path, capsys):
    code = main(["sweep", str(SHORT), "--ray", f"127.0.0.1:{_free_port()}", "--out", str(tmp_path / "out"), "--no-progress"])
    assert code == 2
    assert "error: --ray: no Ray cluster answers at 127.0.0.1:" in capsys.readouterr().err
    assert not read_rows(tmp_path / "out")
