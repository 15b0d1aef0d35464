"""Foxglove live: ``vinum run --foxglove`` watched by the Foxglove WebSocket protocol's own client.

The client is ``tests/foxglove_client/watch.mjs``: ``@foxglove/ws-protocol``'s
``FoxgloveClient`` (over the ``ws`` package, node 20 having no global WebSocket), which
subscribes every advertised channel and decodes each ``ros2msg``/CDR message with the
libraries Foxglove decodes ROS 2 channels with (``@foxglove/rosmsg`` for the schema,
``@foxglove/rosmsg2-serialization`` for the CDR), printing what it got as JSON lines.
Its npm packages are installed by ``npm ci --prefix tests/foxglove_client`` (.ci/run).
The tests start real servers (a simulated mission through ``vinum run``; the token gate
in front of the Foxglove SDK's server) and check what the client decoded against the
run's own record.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from vinum_bt.robot.trial_topics import TOPICS

pytestmark = pytest.mark.slow  # a mission watched over the Foxglove SDK

REPO = Path(__file__).resolve().parent.parent
CLIENT = REPO / "tests" / "foxglove_client"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class _Watcher:
    """``node watch.mjs URL``: the Foxglove client in a subprocess, its JSON lines collected as they come."""

    def __init__(self, url: str, seconds: float = 600) -> None:
        node = shutil.which("node")
        if node is None or not (CLIENT / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
            pytest.fail(f"the Foxglove client needs node and its packages: npm ci --prefix {CLIENT.relative_to(REPO)}")
        self.proc = subprocess.Popen([node, str(CLIENT / "watch.mjs"), url, str(seconds)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.lines: list[dict] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(json.loads(line))

    def messages(self, topic: str) -> list[dict]:
        return [line for line in self.lines if line["op"] == "message" and line["topic"] == topic]

    def wait(self, done: Callable[[], bool], timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not done() and self.proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)

    def finish(self, timeout: float = 180) -> list[dict]:
        """Wait for the client to end (the server closed the connection), else stop it; returns every line.

        On a loaded machine the client may still be decoding a backlog of messages when the
        server goes: its 'close' comes after them, so the wait is generous (and bounded).
        """
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._reader.join(timeout=60)
        return self.lines

    def stop(self) -> list[dict]:
        if self.proc.poll() is None:
            self.proc.terminate()
        return self.finish()


def _start(*args: str, tmp_path: Path) -> tuple[subprocess.Popen, list[str]]:
    env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "vinum_bt", "run", "--view", "none", "--out", str(tmp_path / "out"), *args],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(iter(proc.stderr.readline, "")), daemon=True).start()
    return proc, lines


def _wait_for(lines: list[str], text: str, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not any(text in line for line in lines):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"never printed {text!r}: {''.join(lines)}")
        time.sleep(0.1)


def _running_leaves(status: dict) -> list[str]:
    parents = {node["parent"] for node in status["nodes"]}
    return [node["name"] for node in status["nodes"] if node["status"] == "RUNNING" and node["id"] not in parents]


def test_the_foxglove_client_library_subscribes_and_decodes_every_channel_of_a_run(tmp_path: Path) -> None:
    from vinum_bt.robot.sim.layout import make_layout
    from vinum_bt.robot.sim.scenario import load_scenario

    port = _free_port()
    proc, lines = _start("--foxglove", f"127.0.0.1:{port}", "--speed", "3", tmp_path=tmp_path)  # the default row, 3x real time
    try:
        _wait_for(lines, f"foxglove: ws://127.0.0.1:{port}", proc)
        watcher = _Watcher(f"ws://127.0.0.1:{port}")
        everything = {topic for topic, _ in TOPICS.values()}

        def seen_all() -> bool:  # every channel, and the first vine pruned
            pruned = any(json.loads(line["message"]["data"])["name"] == "prune_started" for line in watcher.messages("/vinum/events"))
            return pruned and everything <= {line["topic"] for line in list(watcher.lines) if line["op"] == "message"}

        watcher.wait(seen_all, timeout=240)  # a loaded machine runs the mission slowly
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)  # Ctrl-C: the run stops, its server closes the connection
        proc.communicate(timeout=120)
    got = watcher.finish()
    assert proc.returncode == 130, "".join(lines)
    errors = [line for line in got if line["op"] in ("error", "timeout")]
    assert not errors, errors
    assert (got[0]["op"], got[0]["name"], got[-1]["op"]) == ("serverInfo", "vinum", "close")
    # every channel the MCAP recorder writes, advertised with its ROS 2 schema, CDR-encoded
    advertised = {c["topic"]: c for line in got if line["op"] == "advertise" for c in line["channels"]}
    assert {topic: (c["schemaName"], c["schemaEncoding"], c["encoding"]) for topic, c in advertised.items()} == {
        topic: (typename, "ros2msg", "cdr") for topic, typename in TOPICS.values()
    }
    received = {line["topic"] for line in got if line["op"] == "message"}
    assert received == set(advertised), sorted(set(advertised) - received)

    # the tree's status after each tick names the running leaf, exactly as the run's own event log has it
    log = [json.loads(line) for line in (tmp_path / "out" / "events.jsonl").read_text().splitlines()[1:]]
    ticks = {e["seq"]: e for e in log if e["kind"] == "tick"}
    statuses = [json.loads(m["message"]["data"]) for m in watcher.messages("/vinum/tree_status")]
    assert len(statuses) > 20 and all(s["tree"] == "vineyard_row" for s in statuses)
    for status in statuses:
        assert [[n["id"], n["status"], n["feedback"]] for n in status["nodes"]] == ticks[status["seq"]]["nodes"]
    leaves = {leaf.rsplit(".", 1)[-1] for status in statuses for leaf in _running_leaves(status)}
    assert {"GoToVine", "PauseForPruning"} <= leaves, leaves
    stamps = [m["logTime"] for m in watcher.messages("/vinum/tree_status")]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]  # live: later and later ticks

    # the vine tracks as markers: a cylinder at each track the run logged last, labelled with the number along
    # the row of the true vine it stands at (tracks are in the believed map: off the truth by the odometry's drift)
    vines = [(t.x, t.y) for t in make_layout(load_scenario("default_row"), seed=0).targets]
    last = watcher.messages("/vinum/tracks")[-1]
    markers = last["message"]["markers"]
    # the tick those markers were sent for (the run logs a few ticks more after the last message the client got)
    sent_for = min((e for e in log if e["kind"] == "tick" and "tracks" in e.get("mission", {})), key=lambda e: abs(e["t"] * 1e9 - last["logTime"]))
    assert abs(sent_for["t"] * 1e9 - last["logTime"]) < 1e6, (sent_for["t"], last["logTime"])
    tracks = sent_for["mission"]["tracks"]
    assert markers[0]["action"] == 3  # DELETEALL, then the current set
    cylinders = [mk for mk in markers if mk["type"] == 3]
    labels = {mk["id"]: mk["text"] for mk in markers if mk["type"] == 9}
    assert [(mk["pose"]["position"]["x"], mk["pose"]["position"]["y"]) for mk in cylinders] == [(t["x"], t["y"]) for t in tracks]
    assert len(cylinders) >= 2 and all(mk["header"]["frame_id"] == "map" for mk in cylinders)
    spacing = math.dist(vines[0], vines[-1]) / (len(vines) - 1)
    for mk in cylinders:
        x, y = mk["pose"]["position"]["x"], mk["pose"]["position"]["y"]
        nearest = min(range(len(vines)), key=lambda k: math.dist((x, y), vines[k]))
        assert math.dist((x, y), vines[nearest]) < spacing / 2, (x, y, vines)
        assert labels[mk["id"]].startswith(f"vine {nearest + 1} ")
    row = watcher.messages("/vinum/row")[-1]["message"]["markers"]
    assert any(mk["type"] == 4 and len(mk["points"]) >= 2 for mk in row)  # the fitted row: a line strip
    # the camera with its calibration, and tf from map to the robot
    image = watcher.messages("/vinum/camera/image/compressed")[-1]["message"]
    info = watcher.messages("/vinum/camera/camera_info")[-1]["message"]
    assert image["format"] == "jpeg" and image["data"]["bytes"] > 1000 and (info["width"], info["height"]) == (672, 376)
    frames = {(t["header"]["frame_id"], t["child_frame_id"]) for m in watcher.messages("/tf") for t in m["message"]["transforms"]}
    assert ("map", "base_link") in frames and ("map", image["header"]["frame_id"]) in frames
    names = {json.loads(m["message"]["data"])["name"] for m in watcher.messages("/vinum/events")}
    assert {"goal_sent", "reached", "prune_started"} <= names, names


def test_foxglove_beyond_loopback_without_a_token_is_refused(tmp_path: Path) -> None:
    proc, lines = _start("--foxglove", "0.0.0.0:8766", tmp_path=tmp_path)
    proc.wait(timeout=120)
    err = "".join(lines)
    assert proc.returncode == 2 and "Traceback" not in err
    assert "without a token" in err and "--token" in err


def test_beyond_loopback_the_client_gets_in_only_with_the_token(tmp_path: Path) -> None:
    from fixtures.viz.trial import WalkingRobot, run_trial

    from vinum_bt.viz.foxglove import FoxgloveLive

    port = _free_port()
    live = FoxgloveLive(WalkingRobot(), "0.0.0.0", port, token="s3cret")
    try:
        assert live.url == f"ws://0.0.0.0:{port}/?token=s3cret"
        for query in ("", "?token=wrong", "?token=s3cret&token=s3cret"):
            refused = _Watcher(f"ws://127.0.0.1:{port}/{query}", seconds=30).finish()
            assert refused[0] == {"op": "error", "message": "Unexpected server response: 403"}, (query, refused)
            assert not [line for line in refused if line["op"] in ("serverInfo", "message")]
        watcher = _Watcher(f"ws://127.0.0.1:{port}/?token=s3cret")
        watcher.wait(lambda: any(line["op"] == "advertise" for line in watcher.lines), timeout=60)
        runner = threading.Thread(target=lambda: run_trial(live, speed=0.01), daemon=True)  # a slow walk: a long stream
        runner.start()
        watcher.wait(lambda: bool(watcher.messages("/vinum/tree_status")), timeout=120)
        got = watcher.stop()
        runner.join(timeout=120)
    finally:
        live.close()
    assert got[0]["op"] == "serverInfo" and got[0]["name"] == "vinum"
    statuses = [json.loads(line["message"]["data"]) for line in got if line["op"] == "message" and line["topic"] == "/vinum/tree_status"]
    assert statuses and statuses[0]["tree"] == "test_row"  # relayed through the gate, decoded as Foxglove decodes it
