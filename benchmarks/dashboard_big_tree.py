"""Does the dashboard stay fluid on a big tree? Drawing cost per frame, small tree vs big.

Builds two synthetic trials -- a 16-node tree and one of ``--nodes`` nodes (default
640: 80 subtrees of 7 leaves) -- whose running leaf walks through every leaf, serves
each in replay mode, opens it in Chromium at 1400x900 and steps the page through every
frame (one animation frame each, the tree view following the running leaf). It reports
the page's own main-thread time per frame (``window.vinumDashboard.cost``) and the
layout time, and the big/small ratio. A frame costing well under 16 ms keeps 60 fps.

    .venv/bin/python benchmarks/dashboard_big_tree.py [--nodes 640] [--frames 300]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.events import NodeInfo, NodeStatus, TickEvent, TreeEvent  # noqa: E402
from vinum_bt.viz.dashboard import Dashboard  # noqa: E402

CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run"]


def trial(groups: int, leaves: int, frames: int) -> list:
    """A root sequence of ``groups`` sequences of ``leaves`` leaves; the running leaf walks along."""
    nodes = [NodeInfo("root", None, "Mission", "Mission", "Sequence", children=tuple(f"g{g}" for g in range(groups)))]
    order = []
    for g in range(groups):
        kids = tuple(f"g{g}l{k}" for k in range(leaves))
        nodes.append(NodeInfo(f"g{g}", "root", f"Mission.Vine{g}", f"Mission/Vine{g}", "Sequence", children=kids))
        for k, kid in enumerate(kids):
            nodes.append(NodeInfo(kid, f"g{g}", f"Mission.Vine{g}.Step{k}ApproachAndPrune", f"Mission/Vine{g}/Step{k}", "NavigateTo", ports={"goal": f"/Mission/goal{g}"}))
            order.append((g, kid))
    events = [TreeEvent("big_tree", "benchmark", tuple(nodes))]
    for seq in range(1, frames + 1):
        g, running = order[(seq * len(order)) // (frames + 1)]
        status = [NodeStatus("root", "RUNNING"), *(NodeStatus(f"g{i}", "RUNNING" if i == g else "INVALID") for i in range(groups))]
        status += [NodeStatus(kid, "RUNNING" if kid == running else "INVALID", "walking" if kid == running else "") for _, kid in order]
        events.append(TickEvent(seq, seq * 0.1, "RUNNING", tuple(status), {"pose": {"x": seq * 0.01, "y": 0.0, "yaw": 0.0}}))
    return events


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
        small = measure(browser, trial(3, 4, args.frames), args.frames)
        big = measure(browser, trial(max(1, args.nodes // 8), 7, args.frames), args.frames)
        browser.close()
    print(f"{'tree':<10}{'nodes':>7}{'ms/frame':>10}{'layout ms':>11}")
    for name, m in (("small", small), ("big", big)):
        print(f"{name:<10}{m['nodes']:>7}{m['ms'] / m['frames']:>10.2f}{m['layoutMs']:>11.1f}")
    print(f"big / small per frame: {(big['ms'] / big['frames']) / (small['ms'] / small['frames']):.1f}x for {big['nodes'] / small['nodes']:.0f}x the nodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
