"""Does the dashboard stay fluid on a big tree? Drawing cost per frame, small tree vs big.

Builds two synthetic trials (tests/fixtures/viz/big_tree.py, which the big-tree browser
test opens too) -- a 16-node tree and one of ``--nodes`` nodes (default 640: 80 subtrees
of 7 leaves) -- whose running leaf walks through every leaf, serves each in replay mode, opens it in Chromium at 1400x900 and steps the page through every
frame (one animation frame each, the tree view following the running leaf). It reports
the page's own main-thread time per frame (``window.vinumDashboard.cost``) and the
layout time, and the big/small ratio. A frame costing well under 16 ms keeps 60 fps.

    .venv/bin/python benchmarks/dashboard_big_tree.py [--nodes 640] [--frames 300]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from fixtures.viz.big_tree import big_trial  # noqa: E402  (the trial the big-tree test opens)

from vinum_bt.viz.dashboard import Dashboard  # noqa: E402

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


STEP = """async (n) => {
  const S = window.vinumDashboard;
  S.cost.frames = 0; S.cost.ms = 0;
  for (let i = 0; i < n; i++) { S.cursor = i; S.dirty = true; await new Promise((r) => requestAnimationFrame(r)); }
  return { frames: S.cost.frames, ms: S.cost.ms, layoutMs: S.cost.layoutMs, nodes: document.querySelectorAll('#tree g.node').length };
}"""


def measure(browser, events: list, frames: int) -> dict:
    dashboard = Dashboard(port=0, mode="replay", history=None)
    for event in events:
        dashboard(event)
    dashboard.start()
    page = browser.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)
    try:
        page.goto(dashboard.url)
        page.wait_for_function(f"window.vinumDashboard.frames.length === {frames}")
        page.evaluate(STEP, min(20, frames))  # warm-up
        return page.evaluate(STEP, frames)
    finally:
        page.close()
        dashboard.stop()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--nodes", type=int, default=640, help="about how many nodes the big tree has")
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=CHROMIUM_ARGS)
        small = measure(browser, big_trial(3, 4, args.frames), args.frames)
        big = measure(browser, big_trial(max(1, args.nodes // 8), 7, args.frames), args.frames)
        browser.close()
    print(f"{'tree':<10}{'nodes':>7}{'ms/frame':>10}{'layout ms':>11}")
    for name, m in (("small", small), ("big", big)):
        print(f"{name:<10}{m['nodes']:>7}{m['ms'] / m['frames']:>10.2f}{m['layoutMs']:>11.1f}")
    print(f"big / small per frame: {(big['ms'] / big['frames']) / (small['ms'] / small['frames']):.1f}x for {big['nodes'] / small['nodes']:.0f}x the nodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
