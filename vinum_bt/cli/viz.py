"""``vinum replay`` and ``vinum report``: look at a recorded trial again (see REPLAY and REPORT)."""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

from vinum_bt.cli.argtypes import number, speed
from vinum_bt.errors import VinumError

__all__ = ["register"]

REPLAY = """Replay a recorded trial. LOG is the event log every `vinum run` writes
(runs/<tree>-<time>/events.jsonl, or --log FILE). By default it serves the web
dashboard on the log (play, pause, scrub and speed are on the page; Ctrl-C stops);
--view tui plays it in the terminal view at --speed times real time; --btlog OUT
writes it as BehaviorTree.CPP's FileLogger2 file (Groot2's replay format) instead.

  vinum replay runs/vineyard_row-20260101-120000/events.jsonl
  vinum replay trial.jsonl --view tui --speed 4
"""

REPORT = """Write the HTML report of a recorded trial: the summary, the row from above,
every vine with its status and arrival error, the time per mission stage, the run's
facts; and its numbers as JSON. `vinum run` writes it at the end of every run; this
makes it again from the log (runs/<tree>-<time>/events.jsonl, or --log FILE).

  vinum report trial.jsonl -o trial.html
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum replay`` and ``vinum report``."""
    p = subparsers.add_parser("replay", help="replay a trial log in the dashboard or the terminal", description=REPLAY, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("log", type=Path, help="trial log (JSONL) written by `vinum run` (its run folder's events.jsonl, or --log)")
    p.add_argument("--view", choices=("dashboard", "tui"), default="dashboard", help="where to replay (default: dashboard)")
    p.add_argument("--host", default="127.0.0.1", help="dashboard address (default 127.0.0.1; others need --token)")
    p.add_argument("--port", type=number(int, low=0, high=65535), default=8765, help="dashboard port (default 8765; 0: any free port)")
    p.add_argument("--token", help="dashboard access token (required beyond loopback)")
    p.add_argument("--speed", type=speed, default=1.0, help="terminal replay speed, times real time (0: at once; default 1)")
    p.add_argument("--btlog", type=Path, metavar="OUT.btlog", help="instead of replaying, write the trial as BT.CPP's FileLogger2 .btlog file")
    p.set_defaults(func=replay_command)

    r = subparsers.add_parser("report", help="write the HTML (and JSON) report of a trial log", description=REPORT, formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("log", type=Path, help="trial log (JSONL) written by `vinum run` (its run folder's events.jsonl, or --log)")
    r.add_argument("-o", "--out", type=Path, help="HTML file to write (default: the log's name with .html)")
    r.add_argument("--json", type=Path, help="JSON file for the numbers (default: the HTML's name with .json)")
    r.set_defaults(func=report_command)


def replay_command(args: argparse.Namespace) -> int:
    """Serve or play the recorded trial until it ends (tui) or Ctrl-C (dashboard)."""
    from vinum_bt.runner.log import read_log

    header, events = read_log(args.log)
    if not events:
        raise VinumError("the trial log holds no events", hint="the run stopped before its first tick; record again")
    if args.btlog is not None:
        from vinum_bt.tree.btlog import write_btlog

        count = write_btlog(header, events, args.btlog)
        print(f"wrote {args.btlog} ({count} status changes)")
        return 0
    if args.view == "tui":
        return _replay_tui(events, args.speed)
    from vinum_bt.viz.dashboard import Dashboard

    dashboard = Dashboard(args.host, args.port, args.token, mode="replay", history=None, port_flag="--port PORT")
    for event in events:
        dashboard(event)
    dashboard.start()
    name = header.get("tree") or "trial"
    print(f"replaying {name} ({len(events)} events) at {dashboard.url}  (Ctrl-C to stop)", file=sys.stderr)
    stop = threading.Event()
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        dashboard.stop()
    return 0


def _replay_tui(events: list, speed: float) -> int:
    from vinum_bt.viz.tui import TerminalView

    view = TerminalView()
    start_wall = time.monotonic()
    first_t = next((e.t for e in events if e.kind == "tick"), 0.0)
    try:
        for event in events:
            if speed > 0 and event.kind == "tick":
                delay = (event.t - first_t) / speed - (time.monotonic() - start_wall)
                if delay > 0:
                    time.sleep(delay)
            view(event)
    except KeyboardInterrupt:
        pass
    finally:
        view.close()
    return 0


def report_command(args: argparse.Namespace) -> int:
    """Write the report of a trial log; prints where it went."""
    from vinum_bt.mission.report import write_report
    from vinum_bt.runner.log import read_log

    header, events = read_log(args.log)
    out_html = args.out or args.log.with_suffix(".html")
    out_json = args.json or out_html.with_suffix(".json")
    extra = {k: v for k, v in header.items() if k not in ("kind", "format", "format_version")}
    report = write_report(events, out_html, out_json, extra={"log": extra})
    s = report["summary"]
    print(f"{report['tree'] or 'trial'}: {report['status']} · {s['vines']} vines, {s['pruned']} pruned, {s['skipped']} skipped, {s['failed']} failed")
    print(f"report: {out_html}\nnumbers: {out_json}")
    return 0
