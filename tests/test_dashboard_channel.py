"""The dashboard's operator channel through a real websockets client: every message
answered, a bad one never kills the connection, only the dashboard's own page may
connect (Origin, Host), the token is unambiguous, and a pause then resume sent from the
dashboard lets the mission finish."""

from __future__ import annotations

import http.client
import json
import threading
import time
from pathlib import Path

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.mission.operator import OperatorJournal
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.runner.operator import Operator
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.viz.dashboard import Dashboard

SHORT_ROW = Path(__file__).parent / "fixtures" / "field" / "short_row.yaml"


@pytest.fixture
def live():
    operator = Operator()
    dashboard = Dashboard(port=0, operator=operator).start()
    yield dashboard, operator
    dashboard.stop()


def _answers(ws) -> dict:
    while True:
        message = json.loads(ws.recv(timeout=10))
        if message["type"] in ("operator_ack", "operator_error"):
            return message


def _send(ws, what: str) -> dict:
    ws.send(json.dumps({"type": "operator", "what": what}))
    return _answers(ws)


def test_every_message_is_answered_and_a_bad_one_leaves_the_connection_usable(live) -> None:
    dashboard, operator = live
    with connect(f"ws://127.0.0.1:{dashboard.port}/ws", open_timeout=10) as ws:
        ws.send("[" * 30000 + "]" * 30000)  # 60 KB of nesting: RecursionError in the JSON decoder
        assert "nested too deeply" in _answers(ws)["message"]
        for bad in ("not json", "[]", json.dumps({"type": "operator", "what": ["pause"]}), json.dumps({"type": "operator", "what": "dance"})):
            ws.send(bad)
            assert _answers(ws)["type"] == "operator_error"
        assert _send(ws, "pause") == {"type": "operator_ack"}
        assert operator.paused
        assert _send(ws, "estop")["type"] == "operator_ack" and operator.estopped
        assert _send(ws, "confirm")["type"] == "operator_error"  # nothing is waiting for it


def test_only_the_dashboards_own_page_may_open_the_socket(live) -> None:
    dashboard, operator = live
    own = f"http://127.0.0.1:{dashboard.port}"
    with pytest.raises(InvalidStatus, match="403"):
        connect(f"ws://127.0.0.1:{dashboard.port}/ws", origin="http://evil.example", open_timeout=10)
    with connect(f"ws://127.0.0.1:{dashboard.port}/ws", origin=own, open_timeout=10) as ws:
        assert _send(ws, "pause")["type"] == "operator_ack"
    assert operator.paused


@pytest.mark.parametrize("path", ["/", "/ws"])
def test_a_rebound_host_name_is_refused(live, path: str) -> None:
    dashboard, _ = live
    conn = http.client.HTTPConnection("127.0.0.1", dashboard.port, timeout=10)
    conn.request("GET", path, headers={"Host": f"evil.example:{dashboard.port}"})
    assert conn.getresponse().status == 421
    conn = http.client.HTTPConnection("127.0.0.1", dashboard.port, timeout=10)
    conn.request("GET", "/", headers={"Host": f"localhost:{dashboard.port}"})
    assert conn.getresponse().status == 200


def test_a_repeated_token_is_refused_whatever_its_order() -> None:
    dashboard = Dashboard(host="127.0.0.1", port=0, token="T0ken").start()
    try:
        for query in ("?token=T0ken&token=wrong", "?token=wrong&token=T0ken", "?token=", ""):
            with pytest.raises(InvalidStatus, match="403"):
                connect(f"ws://127.0.0.1:{dashboard.port}/ws{query}", open_timeout=10)
        with connect(f"ws://127.0.0.1:{dashboard.port}/ws?token=T0ken", open_timeout=10) as ws:
            assert json.loads(ws.recv(timeout=10))["type"] == "hello"
    finally:
        dashboard.stop()


def test_a_host_that_does_not_resolve_is_refused_for_that_reason(tmp_path: Path, capsys) -> None:
    with pytest.raises(VinumError, match="does not resolve"):
        Dashboard(host="garbage.invalid")
    assert main(["run", "--dashboard", "garbage.invalid", "--view", "none", "--max-time", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "does not resolve" in err and "without a token" not in err
    assert not any(tmp_path.iterdir())  # refused before the run folder was made


@pytest.mark.slow
@pytest.mark.parametrize("speed", [None, pytest.param(4.0, marks=pytest.mark.slow)], ids=["flat-out", "paced"])
def test_pause_then_resume_from_the_dashboard_lets_the_mission_finish(speed: float | None) -> None:
    with make_sim_robot(str(SHORT_ROW), "hyqreal", seed=0) as robot:
        context = MissionContext(robot=robot, speed=speed)  # paced: 4 x real time, the pacing a watched run uses
        context.events.subscribe(OperatorJournal(context.operator, context))
        root = build_tree(load_tree("vineyard_row"), context)
        dashboard = Dashboard(port=0, operator=context.operator).start()
        context.events.subscribe(dashboard)
        answers: list[dict] = []

        def operator_at_the_page() -> None:
            with connect(f"ws://127.0.0.1:{dashboard.port}/ws", open_timeout=10) as ws:
                ticks = 0
                while ticks < 40:
                    ticks += json.loads(ws.recv(timeout=30))["type"] == "tick"
                answers.append(_send(ws, "pause"))
                time.sleep(1.0)
                answers.append(_send(ws, "resume"))

        page = threading.Thread(target=operator_at_the_page, daemon=True)
        page.start()
        try:
            result = Runner(root, context, rate_hz=10.0, max_time=300.0).run()
        finally:
            page.join(timeout=30)
            dashboard.stop()
    assert answers == [{"type": "operator_ack"}, {"type": "operator_ack"}]
    assert result.status.name == "SUCCESS", result.reason
    assert result.duration < 300.0
    assert robot.score().to_dict()["visited"] == 4
