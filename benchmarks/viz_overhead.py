"""How much time each viewer costs the tick thread, per published tick event.

Publishes the same realistic tick event (60 nodes, 40 detections, 20 tracks, a row,
a goal) N times to an EventStream with one subscriber at a time and prints the cost
per event and its ratio to the bare cost of making the event's dict (what the JSONL
recorder must do anyway). The dashboard runs with a stalled client attached, so the
number includes the worst case a browser can cause.

    .venv/bin/python benchmarks/viz_overhead.py [N]
"""

from __future__ import annotations

import io
import socket
import sys
import tempfile
import time
from pathlib import Path

from rich.console import Console

from vinum_bt.events import GoalSent, MissionEvent, NodeInfo, NodeStatus, TickEvent, TreeEvent
from vinum_bt.runner.events import EventStream
from vinum_bt.runner.log import JsonlRecorder
from vinum_bt.types import Pose2D, RowLine, TrunkDetection, VineTrack
from vinum_bt.viz.dashboard import Dashboard
from vinum_bt.viz.tui import TerminalView


def _events(n: int) -> tuple[TreeEvent, list[TickEvent | MissionEvent]]:
    nodes = [NodeInfo("0", None, "Mission", "Mission", "Sequence", children=tuple(str(i) for i in range(1, 60)))]
    nodes += [NodeInfo(str(i), "0", f"Leaf{i}", f"Mission/Leaf{i}", "Leaf", {"goal": "/goal"}) for i in range(1, 60)]
    tree = TreeEvent("bench", "bench", tuple(nodes))
    mission = {
        "detections": [TrunkDetection(0.0, i * 0.5, 1.0, score=0.8) for i in range(40)],
        "tracks": [VineTrack(i, i * 1.5, 1.0, 5, 0.02, True) for i in range(20)],
        "row": RowLine((0.0, 1.0), (1.0, 0.0)),
        "goal": Pose2D(3.0, 0.4),
        "current_vine": 2,
    }
    out: list[TickEvent | MissionEvent] = []
    for k in range(n):
        statuses = tuple(NodeStatus(str(i), "RUNNING" if i == k % 60 else "SUCCESS", "ok") for i in range(60))
        out.append(TickEvent(k + 1, k * 0.1, "RUNNING", statuses, {**mission, "pose": Pose2D(k * 0.01, 0.4)}))
        if k % 20 == 0:
            out.append(GoalSent(t=k * 0.1, vine_id=k // 20))
    return tree, out


def _per_event(subscriber, tree: TreeEvent, events: list) -> float:
    stream = EventStream()
    if subscriber is not None:
        stream.subscribe(subscriber)
    stream.publish(tree)
    start = time.perf_counter()
    for event in events:
        stream.publish(event)
    return (time.perf_counter() - start) / len(events)


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    tree, events = _events(n)
    base = _per_event(lambda e: e.to_dict(), tree, events)
    rows = [("to_dict only (reference)", base)]
    with tempfile.TemporaryDirectory() as tmp:
        recorder = JsonlRecorder(Path(tmp) / "bench.jsonl", {})
        rows.append(("JSONL recorder", _per_event(recorder, tree, events)))
        recorder.close()
    dashboard = Dashboard(port=0).start()
    stalled = socket.create_connection(("127.0.0.1", dashboard.port))
    stalled.sendall(b"GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n")
    rows.append(("dashboard (+ stalled client)", _per_event(dashboard, tree, events)))
    dashboard.stop()
    stalled.close()
    view = TerminalView(Console(file=io.StringIO(), force_terminal=True, width=160), plain=False)
    rows.append(("terminal view (live)", _per_event(view, tree, events)))
    view.close()
    plain = TerminalView(Console(file=io.StringIO(), width=160), plain=True)
    rows.append(("terminal view (plain lines)", _per_event(plain, tree, events)))
    print(f"{len(events)} events; cost on the tick thread per event")
    for name, seconds in rows:
        print(f"  {name:<30} {seconds * 1e6:9.1f} µs   x{seconds / base:5.2f}")


if __name__ == "__main__":
    main()
