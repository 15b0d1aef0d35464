"""Watching a whole mission in the dashboard as the operator does, in a real browser.

``vinum run --dashboard`` on the simulator, Debian's chromium driven by Playwright
(the fixtures of test_viz_dashboard.py): the tree view keeps the running leaf inside
the tree panel with its name whole and readable; the details show live port values;
after the run the page keeps the final state, with no controls, until Ctrl-C. A
supervised run (real time by default) puts up the confirmation prompt with a
countdown, and the operator's click is journalled. On a big generated tree (481 nodes,
tests/fixtures/viz/big_tree.py) the running leaf stays in view and readable, and each
frame writes only to the few elements that changed (counted with a MutationObserver).
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from test_viz_dashboard import ARTIFACTS, browser, chromium  # noqa: F401  (the browser fixtures)

REPO = Path(__file__).resolve().parent.parent


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class _Run:
    """``vinum run ... --dashboard`` in a subprocess, its stderr collected as it comes."""

    def __init__(self, tmp_path: Path, *args: str) -> None:
        self.port = _free_port()
        self.out = tmp_path / "out"
        env = {**os.environ, "PYTHONPATH": str(REPO), "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "vinum_bt", "run", "--view", "none", "--out", str(self.out), "--dashboard", f"127.0.0.1:{self.port}", *args],
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.err: list[str] = []
        threading.Thread(target=lambda: self.err.extend(iter(self.proc.stderr.readline, "")), daemon=True).start()
        self.url = f"http://127.0.0.1:{self.port}/"
        self.wait_for("dashboard: http://")

    def wait_for(self, text: str, timeout: float = 180) -> None:
        deadline = time.monotonic() + timeout
        while not any(text in line for line in self.err):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.stop()
                pytest.fail(f"vinum never printed {text!r}: {''.join(self.err)}")
            time.sleep(0.1)

    def events(self) -> list[dict]:
        log = self.out / "events.jsonl"
        return [json.loads(line) for line in log.read_text().splitlines() if line.strip()] if log.is_file() else []

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        self.proc.communicate(timeout=120)
        return self.proc.returncode


def _open(browser, url: str):  # noqa: F811
    page = browser.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)  # lets wait_for_function evaluate
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    page.wait_for_selector("#conn.up")
    return page, errors


_TIP = """() => {
  if (!window.vinumDashboard.settled) return null;  // still gliding to a new leaf
  const panel = document.getElementById('tree-scroll').getBoundingClientRect();
  return [...document.querySelectorAll('#tree g.node.tip')].map((g) => {
    const box = g.querySelector('rect.box').getBoundingClientRect(), name = g.querySelector('text.name');
    const text = name.getBoundingClientRect();
    return { name: g.dataset.name, shown: name.textContent, panel: [panel.left, panel.top, panel.right, panel.bottom],
             box: [box.left, box.top, box.right, box.bottom], text: [text.left, text.top, text.right, text.bottom] };
  });
}"""


@pytest.mark.slow
@pytest.mark.browser
def test_the_tree_view_keeps_the_running_leaf_in_view_through_a_whole_mission(browser, tmp_path: Path) -> None:  # noqa: F811
    run = _Run(tmp_path, "--speed", "2")
    page, errors = _open(browser, run.url)
    try:
        page.wait_for_selector("#tree g.node.tip")
        assert page.locator("#tree g.node").count() > 60  # the main job's tree: too tall to fit readably
        seen: list[str] = []
        deadline = time.monotonic() + 240
        while len(set(seen)) < 3 and time.monotonic() < deadline and page.locator("#ended").is_hidden():
            page.wait_for_timeout(500)
            for tip in page.evaluate(_TIP) or []:
                left, top, right, bottom = tip["panel"]
                bl, bt, br, bb = tip["box"]
                tl, tt, tr, tb = tip["text"]
                if seen and tip["name"] == seen[-1]:
                    continue
                assert left <= bl and br <= right and top <= bt and bb <= bottom, f"{tip['name']} is outside the tree panel: {tip}"
                assert tip["shown"] == tip["name"] and tr <= br, f"{tip['name']}'s name is cut: {tip}"
                assert tb - tt >= 10, f"{tip['name']}'s name is {tb - tt:.1f} px high"
                seen.append(tip["name"])
        assert len(set(seen)) >= 3, seen  # several different leaves, each in view when it ran
        # the running leaf's details: its ports with the values on the blackboard now
        # the running leaf moves every tick: never "stable" for a pointer click, and on a
        # loaded machine the node clicked may be redrawn before its click is handled
        from playwright.sync_api import TimeoutError as PageTimeout

        for _ in range(9):
            page.locator("#tree g.node.tip").first.dispatch_event("click")
            try:
                page.wait_for_selector("#details-body td.value", timeout=3000)
                break
            except PageTimeout:
                continue
        page.wait_for_selector("#details-body td.value")
        values = page.locator("#details-body td.value").all_inner_texts()
        assert any(v not in ("–", "(not set)") for v in values), values
        # the run ends: the final state stays served, with no operator controls
        page.wait_for_selector("#ended:not([hidden])", timeout=240_000)
        assert page.locator("#ended").inner_text().lower() == "run ended · success"
        assert page.locator("#controls").is_hidden()
        run.wait_for("the dashboard still shows it")
        page.reload()
        page.wait_for_selector("#root-status.success")
        assert page.locator("#ended").is_visible() and page.locator("#controls").is_hidden()
        assert "Run ended: SUCCESS" in page.locator("#event-list").inner_text()
        assert run.proc.poll() is None  # still serving
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "dashboard_mission_end.png"))
        assert not errors, errors
    finally:
        page.close()
        code = run.stop()
    assert code == 0  # the mission succeeded; Ctrl-C after it only closed the dashboard
    events = run.events()  # written to the run folder without --log
    assert events[0]["kind"] == "header" and events[-1]["name"] == "run_ended"


@pytest.mark.slow
@pytest.mark.browser
def test_a_supervised_run_at_real_time_asks_with_a_countdown_and_records_the_click(browser, tmp_path: Path) -> None:  # noqa: F811
    run = _Run(tmp_path, "--set", "autonomy=supervised", "--set", "confirm_timeout=30")  # no --speed: real time
    page, errors = _open(browser, run.url)
    try:
        page.wait_for_selector("#controls:not([hidden])")
        assert page.locator('#controls [data-op="pause"]').is_visible() and page.locator('#controls [data-op="resume"]').is_hidden()
        assert page.locator('#controls [data-op="estop"]').is_visible() and page.locator('#controls [data-op="clear_estop"]').is_hidden()
        page.wait_for_selector("#prompt:not([hidden])", timeout=180_000)
        question = page.locator("#prompt-text").inner_text()
        vine = int(re.fullmatch(r"Prune vine (\d+)\?", question).group(1))
        first = int(re.match(r"(\d+) s left", page.locator("#prompt-left").inner_text()).group(1))
        page.wait_for_timeout(2500)
        later = int(re.match(r"(\d+) s left", page.locator("#prompt-left").inner_text()).group(1))
        assert 20 <= first <= 30 and first - 4 <= later <= first - 1  # counting down in the operator's seconds
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(ARTIFACTS / "dashboard_confirm_prompt.png"))
        page.locator('#prompt [data-op="confirm"]').click()
        page.wait_for_selector("#prompt", state="hidden")
        deadline = time.monotonic() + 60
        decision = None
        while decision is None and time.monotonic() < deadline:
            decision = next((e for e in run.events() if e.get("name") == "operator_decision"), None)
            time.sleep(0.3)
        assert decision is not None, "the click was never journalled"
        assert decision["data"] == {"vine_id": vine, "who": "dashboard", "decision": "confirm", "reason": ""}
        assert not errors, errors
    finally:
        page.close()
        code = run.stop()
    assert code == 130  # interrupted mid-row


_STEP_WATCHED = """async ([from, to]) => {
  // step the page frame by frame, recording which elements of the tree each frame wrote to
  const S = window.vinumDashboard, tree = document.getElementById('tree');
  const before = [...tree.querySelectorAll('g.node')];
  let records = [];
  const observer = new MutationObserver((batch) => { records.push(...batch); });  // delivered after each frame's drawing
  observer.observe(tree, { subtree: true, attributes: true, characterData: true, childList: true });
  const touched = [], painted = S.cost.frames;
  for (let i = from; i < to; i++) {
    S.cursor = i; S.dirty = true;
    await new Promise((r) => requestAnimationFrame(r));
    records.push(...observer.takeRecords());
    touched.push(new Set(records.map((r) => (r.target.nodeType === Node.TEXT_NODE ? r.target.parentNode : r.target))).size);
    records = [];
  }
  observer.disconnect();
  const after = [...tree.querySelectorAll('g.node')];
  return { touched, painted: S.cost.frames - painted, nodes: after.length,
           kept: before.length === after.length && before.every((g, i) => g === after[i]),
           tip: [...tree.querySelectorAll('g.node.tip')].map((g) => g.dataset.name) };
}"""


@pytest.mark.slow
@pytest.mark.browser
def test_a_big_tree_follows_its_running_leaf_and_each_frame_touches_only_what_changed(browser) -> None:  # noqa: F811
    from fixtures.viz.big_tree import big_trial

    from vinum_bt.viz.dashboard import Dashboard

    groups, leaves, frames = 60, 7, 120  # 481 nodes, 420 leaves: the running one moves 3-4 leaves a frame
    dashboard = Dashboard(port=0, mode="replay", history=None)
    for event in big_trial(groups, leaves, frames):
        dashboard(event)
    dashboard.start()
    page = browser.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(dashboard.url)
        page.wait_for_function(f"window.vinumDashboard.frames.length === {frames}")
        assert page.locator("#tree g.node").count() == 1 + groups * (1 + leaves)
        # at several moments the running leaf's box is inside the panel and its whole name readable
        for cursor in (3, 57, 118):
            page.evaluate("(i) => { const S = window.vinumDashboard; S.cursor = i; S.dirty = true; S.settled = false; }", cursor)
            (tip,) = page.wait_for_function(f"(() => {{ const tips = ({_TIP})(); return tips && tips.length ? tips : null; }})()").json_value()
            k = ((cursor + 1) * groups * leaves // (frames + 1)) % leaves  # tick seq = cursor + 1
            assert tip["name"] == f"Step{k}ApproachAndPrune", tip
            left, top, right, bottom = tip["panel"]
            bl, bt, br, bb = tip["box"]
            tl, tt, tr, tb = tip["text"]
            assert left <= bl and br <= right and top <= bt and bb <= bottom, f"the running leaf is outside the tree panel: {tip}"
            assert tip["shown"] == tip["name"] and tr <= br and tb - tt >= 10, f"the running leaf's name is cut or unreadable: {tip}"
        # each frame writes to the few elements whose status, text or place changed, not to the whole tree
        stepped = page.evaluate(_STEP_WATCHED, [10, 70])
        assert stepped["painted"] >= 60 and stepped["kept"]  # every frame drew; no node was rebuilt (no re-layout per tick)
        assert stepped["tip"] and stepped["tip"][0] != tip["name"]  # the running leaf moved along
        assert max(stepped["touched"]) <= 30, stepped["touched"]  # of ~1400 elements (481 nodes: box, texts, edge)
        assert not errors, errors
    finally:
        page.close()
        dashboard.stop()
