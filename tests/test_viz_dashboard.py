"""The web dashboard: loopback and tokens, slow clients, and the page in a real browser.

The browser tests drive Debian's chromium with Playwright; the fixture installs the
``chromium`` package with apt-get when it is missing. Screenshots are saved under
tests/artifacts/ (git-ignored).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import threading
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from fixtures.viz.trial import run_trial
from websockets.sync.client import connect

from vinum_bt.errors import VinumError
from vinum_bt.events import TickEvent
from vinum_bt.runner.log import JsonlRecorder, read_log
from vinum_bt.viz.dashboard import Dashboard

ARTIFACTS = Path(__file__).parent / "artifacts"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


# --- binding and tokens ------------------------------------------------------------


def test_binding_beyond_loopback_without_a_token_is_refused() -> None:
    with pytest.raises(VinumError, match="without a token") as caught:
        Dashboard(host="0.0.0.0")
    assert "--token" in str(caught.value)
    Dashboard(host="0.0.0.0", token="s3cret")  # allowed with a token
    Dashboard(host="::1")  # IPv6 loopback needs none


def test_a_port_in_use_is_a_clear_error() -> None:
    first = Dashboard(port=0).start()
    try:
        with pytest.raises(VinumError, match=f"cannot serve the dashboard on 127.0.0.1:{first.port}"):
            Dashboard(port=first.port).start()
    finally:
        first.stop()


def _get(url: str) -> tuple[int, str]:
    try:
        with urllib.request.urlopen(url, timeout=10) as response:
            return response.status, response.read().decode()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode()


def test_with_a_token_the_page_and_socket_need_it() -> None:
    dashboard = Dashboard(port=0, token="s3cret").start()
    try:
        base = f"http://127.0.0.1:{dashboard.port}"
        assert dashboard.url.endswith("/?token=s3cret")
        assert _get(base + "/")[0] == 403
        assert _get(base + "/?token=wrong")[0] == 403
        status, body = _get(base + "/?token=s3cret")
        assert status == 200 and '<svg id="tree"' in body
        assert _get(base + "/dashboard.js")[0] == 200  # code only, no trial data
        assert _get(base + "/secrets")[0] == 404
        with pytest.raises(Exception, match="403"):
            connect(f"ws://127.0.0.1:{dashboard.port}/ws", open_timeout=10).close()
        with connect(f"ws://127.0.0.1:{dashboard.port}/ws?token=s3cret", open_timeout=10) as ws:
            assert json.loads(ws.recv(timeout=10))["type"] == "hello"
    finally:
        dashboard.stop()


# --- slow clients never slow the ticking ----------------------------------------------


def _stalled_client(port: int) -> socket.socket:
    """A browser that opens the WebSocket and then never reads another byte."""
    sock = socket.socket()
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    sock.sendall(
        b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n"
    )
    assert sock.recv(12) == b"HTTP/1.1 101"
    return sock


@pytest.mark.slow
def test_a_stalled_client_does_not_change_the_tick_rate() -> None:
    baseline, _ = run_trial(speed=0.02)  # a slow walk: many ticks, many frames
    dashboard = Dashboard(port=0, queue_size=8).start()
    stalled = _stalled_client(dashboard.port)
    seen: list[int] = []
    with connect(f"ws://127.0.0.1:{dashboard.port}/ws", open_timeout=10, max_size=None) as reader:
        assert json.loads(reader.recv(timeout=10))["type"] == "hello"

        def read() -> None:  # a healthy second client, reading everything it gets
            while not seen or seen[-1] != baseline.ticks:
                frame = json.loads(reader.recv(timeout=30))
                if frame["type"] == "tick":
                    seen.append(frame["seq"])

        thread = threading.Thread(target=read, daemon=True)
        thread.start()
        outcome: dict = {}
        runner = threading.Thread(target=lambda: outcome.update(run=run_trial(dashboard, speed=0.02)), daemon=True)
        runner.start()
        runner.join(timeout=120)  # a hang guard, not a timing assertion
        assert not runner.is_alive(), "the run hung behind a stalled client"
        result, _ = outcome["run"]
        stats = dashboard.client_stats()
        thread.join(timeout=60)
    dashboard.stop()
    stalled.close()
    # the same ticks over the same simulated time as without any dashboard
    assert result.ticks == baseline.ticks and result.duration == baseline.duration
    assert result.reason == "success"
    assert max(s["dropped"] for s in stats) > 0  # the stalled client lost frames...
    assert seen and seen[-1] == result.ticks  # ...the healthy one still got the newest
    assert seen == sorted(seen)


def test_several_clients_get_the_tree_and_the_history() -> None:
    dashboard = Dashboard(port=0).start()
    try:
        result, _ = run_trial(dashboard)
        for _ in range(3):
            with connect(f"ws://127.0.0.1:{dashboard.port}/ws", open_timeout=10, max_size=None) as ws:
                hello = json.loads(ws.recv(timeout=10))
                assert hello == {"type": "hello", "mode": "live", "frames": result.ticks, "version": hello["version"]}
                assert json.loads(ws.recv(timeout=10))["tree_name"] == "test_row"
                seqs = [json.loads(ws.recv(timeout=10))["seq"] for _ in range(result.ticks)]
                assert seqs == list(range(1, result.ticks + 1))
    finally:
        dashboard.stop()


# --- the page in a real browser -----------------------------------------------------------


@pytest.fixture(scope="module")
def chromium() -> str:
    path = shutil.which("chromium") or "/usr/bin/chromium"
    if not Path(path).exists():
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        if subprocess.run(["apt-get", "install", "-y", "chromium"], env=env, capture_output=True).returncode != 0:
            subprocess.run(["apt-get", "update"], env=env, check=True, capture_output=True)
            subprocess.run(["apt-get", "install", "-y", "chromium"], env=env, check=True, capture_output=True)
        path = shutil.which("chromium") or "/usr/bin/chromium"
    return path


@pytest.fixture(scope="module")
def browser(chromium):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def trial_events():
    _, events = run_trial()
    return events


def _node(page, name: str, nth: int = 0):
    return page.locator(f'#tree g.node[data-name="{name}"]').nth(nth)


def _pixels(page, colour: tuple[int, int, int]) -> int:
    """How many map pixels have ``colour`` (a vine fill): the map really draws vines."""
    return page.evaluate(
        """([r, g, b]) => { const c = document.getElementById('map'); const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        let n = 0; for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i]-r) < 4 && Math.abs(d[i+1]-g) < 4 && Math.abs(d[i+2]-b) < 4) n++; return n; }""",
        list(colour),
    )


@pytest.mark.slow
@pytest.mark.browser
def test_live_dashboard_in_a_browser(browser, trial_events) -> None:
    # the trial arrives in two bursts, faster than any mission ticks: a queue that holds all of it,
    # so that a slow browser on a loaded machine gets every frame (dropping is tested above)
    dashboard = Dashboard(port=0, queue_size=len(trial_events) + 8).start()
    errors: list[str] = []
    page = browser.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)  # lets wait_for_function evaluate
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(dashboard.url)
        page.wait_for_selector("#conn.up")
        upto = next(i for i, e in enumerate(trial_events) if isinstance(e, TickEvent) and e.seq == 2)
        for event in trial_events[: upto + 1]:
            dashboard(event)
        # the tree appears, drawn as a tree: children to the right of their parent
        page.wait_for_selector('#tree g.node[data-name="Search"][data-status="RUNNING"]')
        assert page.locator("#tree g.node").count() == 16 and page.locator("#tree path.edge").count() == 15
        mission_x = _node(page, "Mission").bounding_box()["x"]
        assert _node(page, "Search").bounding_box()["x"] > mission_x
        assert page.locator("#tree path.edge.running").count() >= 1
        # statuses change as ticks arrive
        for event in trial_events[upto + 1 :]:
            dashboard(event)
        page.wait_for_selector("#root-status.success")
        assert _node(page, "Search").get_attribute("data-status") == "SUCCESS"
        assert _node(page, "Prune", 3).get_attribute("data-status") == "SUCCESS"
        # a click shows the node's details
        _node(page, "Prune", 2).click()
        page.wait_for_function("document.getElementById('details-body').textContent.includes('Vine2/Prune')")  # drawn on the next frame
        details = page.locator("#details-body").inner_text()
        assert "Prune" in details and "SUCCESS" in details and "skipped: out of reach" in details and "Mission/Row/Vine2/Prune" in details
        # folding a subtree hides its nodes
        page.locator("#tree-fit").click()  # the whole tree in view
        page.wait_for_timeout(100)
        page.locator("#tree g.fold").nth(1).click()  # Row's fold button
        page.wait_for_function("document.querySelectorAll('#tree g.node').length < 16")
        assert "hidden" in page.locator("#tree").inner_html()
        page.locator("#tree g.fold").nth(1).click()
        # the map shows the vines with ids and status
        chips = page.locator("#vine-chips .chip")
        assert chips.count() == 4
        assert [chips.nth(i).get_attribute("data-status") for i in range(4)] == ["pruned", "pruned", "skipped", "pruned"]
        assert _pixels(page, (0x66, 0xBB, 0x6A)) > 50 and _pixels(page, (0xFF, 0xCA, 0x28)) > 15
        assert page.locator("#c-pruned").inner_text() == "3" and page.locator("#c-visited").inner_text() == "4"
        assert "Vine 2 skipped: out of reach" in page.locator("#event-list").inner_text()
        # scrubbing back shows an earlier tick
        page.locator("#scrub").fill("10")
        page.wait_for_function("document.getElementById('scrub-label').textContent.startsWith('tick 11 ')")
        assert _node(page, "Approach").get_attribute("data-status") == "RUNNING"
        assert page.locator("#c-pruned").inner_text() == "0"
        page.locator("#live").click()
        page.wait_for_selector("#root-status.success")
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "dashboard_live.png"))
        assert not errors, errors
    finally:
        page.close()
        dashboard.stop()


@pytest.mark.slow
@pytest.mark.browser
def test_replay_page_plays_pauses_and_scrubs(browser, tmp_path: Path) -> None:
    recorder = JsonlRecorder(tmp_path / "trial.jsonl", {})
    result, _ = run_trial(recorder)
    recorder.close()
    _, events = read_log(tmp_path / "trial.jsonl")
    dashboard = Dashboard(port=0, mode="replay", history=None)
    for event in events:
        dashboard(event)
    dashboard.start()
    errors: list[str] = []
    page = browser.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)  # lets wait_for_function evaluate
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(dashboard.url)
        page.wait_for_selector("#mode.replay")
        page.wait_for_function(f"window.vinumDashboard.frames.length === {result.ticks}")
        # a replay opens paused on the first tick
        assert page.locator("#scrub-label").inner_text().startswith(f"tick 1 / {result.ticks}")
        assert _node(page, "Search").get_attribute("data-status") == "RUNNING"
        assert page.locator("#live").is_hidden()
        # a replay takes no operator input: no control shows, whatever the CSS says
        assert page.locator("#controls").is_hidden() and page.locator("#prompt").is_hidden()
        assert page.locator("[data-op]:visible").count() == 0
        page.locator("#play").click()
        page.wait_for_selector("#root-status.success")  # played to the end, where it stops
        assert page.locator("#play").inner_text() == "▶"
        assert page.locator("#scrub-label").inner_text().startswith(f"tick {result.ticks} / {result.ticks}")
        page.locator("#scrub").fill("30")
        page.wait_for_function("document.getElementById('scrub-label').textContent.startsWith('tick 31 ')")
        assert page.locator("#c-pruned").inner_text() == "1"
        page.keyboard.press("ArrowRight")
        page.wait_for_function("document.getElementById('scrub-label').textContent.startsWith('tick 32 ')")
        page.select_option("#speed", "1")  # slow enough that the pause below lands mid-play
        page.locator("#play").click()
        page.wait_for_function("!document.getElementById('scrub-label').textContent.startsWith('tick 32 ')")
        page.locator("#play").click()  # pause
        label = page.locator("#scrub-label").inner_text()
        page.wait_for_timeout(300)
        assert page.locator("#scrub-label").inner_text() == label  # paused stays put
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "dashboard_replay.png"))
        assert not errors, errors
    finally:
        page.close()
        dashboard.stop()
