"""Foxglove live: ``vinum run --foxglove`` seen by a client speaking the Foxglove WebSocket protocol.

The protocol's own client library (``@foxglove/ws-protocol``) is on npm only, not on
PyPI, so the client here is the ``websockets`` library speaking the documented
protocol (serverInfo, advertise, subscribe, binary message data; the SDK's server
negotiates it as the ``foxglove.sdk.v1`` subprotocol and refuses a handshake without
one), and the CDR payloads are decoded with rosbags' ROS 2 typestore, the way Foxglove
decodes ``ros2msg`` channels.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from websockets.exceptions import ConnectionClosed, InvalidStatus
from websockets.sync.client import connect

from vinum_bt.robot.ros2.types import jazzy_typestore

pytestmark = pytest.mark.slow  # a mission watched over the Foxglove SDK

REPO = Path(__file__).resolve().parent.parent
SUBPROTOCOL = "foxglove.sdk.v1"  # what the SDK server accepts; the messages are foxglove.websocket.v1's
WANTED = {"/vinum/tree_status", "/vinum/tracks", "/vinum/row", "/vinum/events", "/tf"}


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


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


def test_a_foxglove_client_subscribes_and_gets_tree_status_and_markers_during_a_run(tmp_path: Path) -> None:
    port = _free_port()
    proc, lines = _start("--foxglove", f"127.0.0.1:{port}", "--speed", "3", tmp_path=tmp_path)
    store = jazzy_typestore()
    got: dict[str, list] = {}
    try:
        _wait_for(lines, f"foxglove: ws://127.0.0.1:{port}", proc)
        with connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo" and info["name"] == "vinum"
            channels: dict[int, dict] = {}
            subscribed: dict[int, dict] = {}
            deadline = time.monotonic() + 240  # a loaded machine runs the mission slowly
            while time.monotonic() < deadline and not (WANTED <= set(got) and len(got["/vinum/tracks"]) >= 2):
                try:
                    message = ws.recv(timeout=30)
                except ConnectionClosed:  # the run ended: check what came
                    break
                if isinstance(message, str):
                    data = json.loads(message)
                    if data["op"] == "advertise":
                        for channel in data["channels"]:
                            channels[channel["id"]] = channel
                        new = [{"id": len(subscribed) + i + 1, "channelId": c["id"]} for i, c in enumerate(data["channels"]) if c["topic"] in WANTED]
                        for sub in new:
                            subscribed[sub["id"]] = channels[sub["channelId"]]
                        if new:
                            ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    continue
                opcode, sub_id, stamp = struct.unpack_from("<BIQ", message)
                assert opcode == 1  # message data
                channel = subscribed[sub_id]
                assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
                got.setdefault(channel["topic"], []).append((stamp, store.deserialize_cdr(message[13:], channel["schemaName"])))
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
    assert WANTED <= set(got), sorted(got)
    # the tree's status, as JSON in a std_msgs/String: the running tree of the main job
    snapshot = json.loads(got["/vinum/tree_status"][-1][1].data)
    assert "VineyardRow" in json.dumps(snapshot)
    # the vine tracks as markers: cylinders with id labels, growing as the robot walks
    markers = got["/vinum/tracks"][-1][1].markers
    assert any(mk.type == 3 for mk in markers) and any(mk.text for mk in markers if mk.type == 9)
    assert got["/vinum/row"][-1][1].markers
    stamps = [stamp for stamp, _ in got["/vinum/tree_status"]]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]  # live: later and later ticks
    assert proc.returncode == 130


def test_foxglove_beyond_loopback_without_a_token_is_refused(tmp_path: Path) -> None:
    proc, lines = _start("--foxglove", "0.0.0.0:8766", tmp_path=tmp_path)
    proc.wait(timeout=120)
    err = "".join(lines)
    assert proc.returncode == 2 and "Traceback" not in err
    assert "without a token" in err and "--token" in err


def test_beyond_loopback_only_a_client_with_the_token_gets_in(tmp_path: Path) -> None:
    from fixtures.viz.trial import WalkingRobot, run_trial

    from vinum_bt.viz.foxglove import FoxgloveLive

    port = _free_port()
    live = FoxgloveLive(WalkingRobot(), "0.0.0.0", port, token="s3cret")
    store = jazzy_typestore()
    try:
        assert live.url == f"ws://0.0.0.0:{port}/?token=s3cret"
        for query in ("", "?token=wrong", "?token=s3cret&token=s3cret"):
            with pytest.raises(InvalidStatus, match="403"):
                connect(f"ws://127.0.0.1:{port}/{query}", subprotocols=[SUBPROTOCOL], open_timeout=10).close()
        with connect(f"ws://127.0.0.1:{port}/?token=s3cret", subprotocols=[SUBPROTOCOL], open_timeout=10, max_size=None) as ws:
            assert json.loads(ws.recv(timeout=10))["op"] == "serverInfo"
            runner = threading.Thread(target=lambda: run_trial(live, speed=0.01), daemon=True)  # a slow walk: a long stream
            runner.start()
            status = None
            deadline = time.monotonic() + 120
            while status is None and time.monotonic() < deadline:
                message = ws.recv(timeout=30)
                if isinstance(message, str):
                    data = json.loads(message)
                    if data["op"] == "advertise":
                        wanted = [c for c in data["channels"] if c["topic"] == "/vinum/tree_status"]
                        if wanted:
                            channel = wanted[0]
                            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": channel["id"]}]}))
                    continue
                status = json.loads(store.deserialize_cdr(message[13:], channel["schemaName"]).data)
            runner.join(timeout=120)
        assert status is not None and status["tree"] == "test_row"  # relayed through the gate, decoded as Foxglove would
    finally:
        live.close()
