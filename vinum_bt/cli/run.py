"""``vinum run``: build a tree with a robot adapter injected and tick it to the end.

With no arguments it runs the main job: ``trees/vineyard_row.yaml`` on the default
simulated vineyard with the HyQReal profile, and ends with the paper's measure (the
arm-base arrival error per vine, mean and std). Everything a run produces goes to
``--out`` (default ``runs/<tree>-<time>/``): the event log (``events.jsonl``, or
``--log FILE``), the score table as JSON and a top-down PNG (simulator), the HTML
report.

Pacing (simulator): ``--speed FACTOR`` runs the simulated robot at FACTOR times real
time (1: real time, as in the field; 0: as fast as the computer goes). Without
``--speed`` a run nobody watches goes as fast as possible, and a run with a person in
the loop -- supervised autonomy, the terminal view (``--view tui``, the default on a
terminal), the web dashboard or Foxglove -- runs in real time.
Operator timeouts (the confirmation's) count in the operator's time, whatever the
pace. With the dashboard, the page keeps serving the final state after the run until
Ctrl-C.

Field use (docs/field.md): ``--ledger FILE`` records every vine in a crash-safe
SQLite ledger; ``--resume FILE`` continues that row (vines done are never visited
again). The operator pauses, e-stops and confirms from the terminal view (keys),
the dashboard (buttons) or ROS 2; ``--set autonomy=supervised`` asks before each
pruning.

Exit codes: 0 when the tree ends in SUCCESS with the job done, 4 when it ends in
SUCCESS with work left undone (a row with skipped, failed or suspected-missing vines,
or confirmed vines never visited: the "ROW INCOMPLETE" headline names them; tree
params ``max_skipped``, ``max_failed``, ``max_missing`` set what a complete row may
lack), 1 on FAILURE or timeout or when a leaf
raised an unexpected error (one line names the leaf's path and the error; the report
is still written), 2 for bad
input, 3 when a record the run must keep (the --ledger / --resume ledger, the trial log
(--log, the run folder's events.jsonl by default), the --record MCAP) could not be written: the robot is held at once, the
mission stops, and one line names the file and the cause (everything committed
before the fault stays in the file); 130 when interrupted (Ctrl-C / SIGTERM), after
running behaviours have been terminated and their goals cancelled.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vinum_bt.cli.argtypes import MAX_RATE_HZ, SEED, positive, speed
from vinum_bt.errors import RECORD_EXIT_CODE, RecordError, VinumError

__all__ = ["register", "parse_host_port"]

DEFAULT_TREE = "vineyard_row"


def parse_host_port(text: str, default_port: int = 8765, flag: str = "--dashboard") -> tuple[str, int]:
    """``HOST:PORT``, ``HOST`` or ``:PORT`` -> (host, port); bad values are a VinumError."""
    host, _, port_text = text.rpartition(":") if ":" in text else (text, "", "")
    host = host or "127.0.0.1"
    if not port_text:
        return host, default_port
    try:
        port = int(port_text)
    except ValueError:
        raise VinumError(f"{flag}: port '{port_text}' is not a number", hint=f"use HOST:PORT, e.g. 127.0.0.1:{default_port}") from None
    if not 0 < port < 65536:
        raise VinumError(f"{flag}: port {port} is out of range", hint="use a port between 1 and 65535")
    return host, port


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum run``."""
    p = subparsers.add_parser("run", help="run a mission tree (default: the simulated vineyard row)", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("tree", nargs="?", default=DEFAULT_TREE, help="tree file or built-in tree name (default: vineyard_row)")
    p.add_argument("--robot", choices=("sim", "ros2", "replay"), default="sim", help="robot adapter (default: sim)")
    p.add_argument("--scenario", help="simulated scenario (built-in name or YAML path; default: the tree's `defaults: scenario`, else default_row)")
    p.add_argument("--profile", help="robot profile (built-in name or YAML path; default: the tree's `defaults: profile`, else hyqreal)")
    p.add_argument("--seed", type=SEED, default=0, help="simulator seed")
    p.add_argument("--bag", type=Path, help="rosbag2 to replay (with --robot replay)")
    p.add_argument("--ros-params", type=Path, help="ROS 2 adapter parameters file (with --robot ros2)")
    p.add_argument("--rate", type=positive(float, MAX_RATE_HZ), default=10.0, help="tick rate in Hz (default 10, at most 1000)")
    p.add_argument(
        "--speed",
        type=speed,
        metavar="FACTOR",
        help="simulator pace, times real time (1: real time; 0: as fast as possible; default: real time with supervised autonomy, the terminal view, --dashboard or --foxglove, else as fast as possible)",
    )
    p.add_argument("--max-time", type=positive(float), default=1800.0, help="stop after this many mission seconds (default 1800)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE", help="override a tree param (repeatable)")
    p.add_argument("--config", type=Path, help="YAML file of param overrides")
    p.add_argument("--behaviours", dest="behaviour_dirs", action="append", type=Path, default=[], metavar="DIR", help="extra folder of behaviour modules")
    p.add_argument("--view", choices=("auto", "tui", "plain", "none"), default="auto", help="live view (auto: tui on a terminal, plain lines otherwise)")
    p.add_argument("--dashboard", nargs="?", const="127.0.0.1:8765", metavar="HOST:PORT", help="serve the live web dashboard (default 127.0.0.1:8765)")
    p.add_argument("--token", help="access token of the dashboard and Foxglove (required to bind beyond loopback)")
    p.add_argument(
        "--foxglove",
        nargs="?",
        const="127.0.0.1:8766",
        metavar="HOST:PORT",
        help="stream the trial live to Foxglove (the --record channels; default 127.0.0.1:8766, beyond loopback with --token; needs the foxglove extra)",
    )
    p.add_argument("--log", type=Path, help="record the event stream as JSONL (default: events.jsonl in the run folder)")
    p.add_argument("--record", type=Path, help="record the trial as a rosbag2 MCAP")
    p.add_argument(
        "--record-raw",
        action="store_true",
        help="with --record: also every raw camera, depth, camera_info and tf message, so the trial replays (--robot replay, vinum detect --bag)",
    )
    p.add_argument("--ledger", type=Path, help="per-vine ledger (SQLite) to write")
    p.add_argument("--resume", type=Path, help="continue the row recorded in this ledger (of the same tree, profile and row)")
    p.add_argument("--row", help="the vineyard/row id, recorded in a --ledger and checked on --resume (default: the simulated scenario)")
    p.add_argument("--force-resume", action="store_true", help="--resume a ledger written for another tree, profile or row (journalled)")
    p.add_argument("--out", type=Path, help="folder for the score, plot and report (default runs/<tree>-<time>)")
    p.add_argument("--perception-config", type=Path, help="perception settings file for the detectors (default config/perception.yaml), e.g. a Mask R-CNN checkpoint and threads")
    p.set_defaults(func=run_command)


def _make_robot(args: argparse.Namespace) -> Any:
    if args.robot == "sim":
        from vinum_bt.robot.sim import make_sim_robot

        return make_sim_robot(args.scenario, args.profile, seed=args.seed)
    if args.robot == "replay":
        if args.bag is None:
            raise VinumError("--robot replay needs --bag BAG", hint="vinum run --robot replay --bag trial.mcap TREE")
        from vinum_bt.robot.replay import make_replay_robot

        return make_replay_robot(args.bag, args.profile)
    from vinum_bt.robot.ros2.adapter import make_ros2_robot

    return make_ros2_robot(args.profile, params_file=args.ros_params)


_PLAIN = {"auto": None, "plain": True, "tui": False}  # --view -> TerminalView's plain


def _live_view(mode: str, operator: Any) -> Any:
    if mode == "none":
        return None
    from vinum_bt.viz.tui import TerminalView

    return TerminalView(plain=_PLAIN[mode], operator=operator)


def run_command(args: argparse.Namespace) -> int:
    """Load, build and run the tree; print the score; return the exit code."""
    from vinum_bt.resources import tree_path
    from vinum_bt.tree import load_tree, parse_set

    path = tree_path(args.tree)
    spec = load_tree(path, params=parse_set(args.sets), config=args.config, behaviour_dirs=args.behaviour_dirs)
    for warning in spec.warnings:
        print(warning.format(), file=sys.stderr)
    args.scenario = args.scenario or spec.defaults.get("scenario") or "default_row"
    args.profile = args.profile or spec.defaults.get("profile") or "hyqreal"
    host_port = parse_host_port(args.dashboard) if args.dashboard is not None else None
    if host_port is not None:
        from vinum_bt.viz.dashboard import Dashboard

        Dashboard.check_binding(host_port[0], host_port[1], args.token)
    out_dir = args.out or Path("runs") / f"{spec.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    _check_before_start(args, spec.name, out_dir)

    pace = _pace(args, spec.params)
    with _make_robot(args) as robot:
        return _run_with(args, spec, robot, out_dir, host_port, pace)


def _row(args: argparse.Namespace) -> str:
    """The row a ledger belongs to: the operator's --row, else the simulated scenario."""
    if args.row is not None:
        return args.row
    return f"scenario {Path(args.scenario).stem}" if args.robot == "sim" else ""


def _check_before_start(args: argparse.Namespace, tree_name: str, out_dir: Path) -> None:
    """The input files valid, every output path writable and the ledger this row's, before
    the robot or the simulator exists and before anything is written."""
    from vinum_bt.cli.outputs import check_outputs
    from vinum_bt.robot.profile import load_profile

    if args.ledger and args.resume:
        raise VinumError("--ledger and --resume are both given", hint="--ledger FILE starts a new ledger, --resume FILE continues one: pass one of them")
    profile = load_profile(args.profile).name
    if args.robot == "sim":
        from vinum_bt.robot.sim.scenario import load_scenario

        load_scenario(args.scenario)
    if args.robot in ("ros2", "replay") or args.record_raw:
        from vinum_bt.robot.ros2.config import load_ros2_config

        load_ros2_config(args.ros_params or profile)
    if args.perception_config is not None:  # the leaves read it when the tree is built: refused here, before anything runs
        from vinum_bt.perception.config import load_perception_config

        load_perception_config(args.perception_config)
    if args.ledger or args.resume:
        from vinum_bt.mission.ledger import Ledger

        Ledger.check(args.resume or args.ledger, tree=tree_name, profile=profile, row=_row(args), resume=args.resume is not None, force=args.force_resume)
    check_outputs(out_dir, {"--log": args.log, "--record": args.record, "--ledger": args.ledger})


def _pace(args: argparse.Namespace, params: dict[str, Any]) -> float | None:
    """Mission seconds per wall second for the run (None: as fast as possible); see the docstring."""
    if args.robot != "sim":
        if args.speed is not None:
            raise VinumError(f"--speed applies to the simulator, not to --robot {args.robot}", hint="a real robot (or a replayed bag) runs in real time: drop --speed")
        return 1.0
    if args.speed is not None:
        return args.speed or None
    from vinum_bt.viz.tui import draws_live

    terminal_view = args.view != "none" and draws_live(_PLAIN[args.view])  # --view tui, or auto on a terminal
    watched = params.get("autonomy") == "supervised" or args.dashboard is not None or args.foxglove is not None or terminal_view
    return 1.0 if watched else None


def _run_with(args: argparse.Namespace, spec: Any, robot: Any, out_dir: Path, host_port: tuple[str, int] | None, pace: float | None) -> int:
    """Run ``spec`` on ``robot`` with the run's operator, records and viewers; return the exit code."""
    from vinum_bt import __version__
    from vinum_bt.mission.operator import OperatorJournal
    from vinum_bt.runner.context import MissionContext
    from vinum_bt.runner.loop import Runner
    from vinum_bt.tree import build_tree

    context = MissionContext(robot=robot, speed=pace)  # puts the hold gate in front of the adapter
    operator = context.operator
    if args.perception_config is not None:
        context.services["perception_config"] = args.perception_config
    context.events.subscribe(OperatorJournal(operator, context))
    closers: list[Callable[[], None]] = []
    events: list = []
    context.events.subscribe(events.append)
    dashboard = None
    header = {"tree": spec.name, "source": spec.source, "version": __version__, "robot": args.robot, "profile": robot.profile.name, "params": spec.params, "speed": pace}
    if args.robot == "sim":
        header.update(scenario=args.scenario, seed=args.seed)
    try:
        if args.record_raw and not args.record:
            raise VinumError("--record-raw needs --record FILE.mcap", hint="vinum run --record trial.mcap --record-raw")
        if args.ledger or args.resume:
            from vinum_bt.mission.ledger import Ledger, RowLedger

            georeference = robot.scenario.georeference if args.robot == "sim" else None  # the vineyard config's, for WGS84 exports
            ledger = Ledger.open(
                args.resume or args.ledger,
                tree=spec.name,
                profile=robot.profile.name,
                row=_row(args),
                resume=args.resume is not None,
                force=args.force_resume,
                georeference=georeference,
            )
            closers.append(ledger.close)
            row_ledger = RowLedger(ledger)
            context.services["ledger"] = row_ledger
            context.events.subscribe(row_ledger, record=True)
        root = build_tree(spec, context)
        from vinum_bt.runner.log import JsonlRecorder

        out_dir.mkdir(parents=True, exist_ok=True)
        recorder = JsonlRecorder(args.log or out_dir / "events.jsonl", header)
        context.events.subscribe(recorder, record=True)
        closers.append(recorder.close)
        if args.record:
            from vinum_bt.robot.ros2.record import McapRecorder

            raw = None
            if args.record_raw:
                from vinum_bt.robot.ros2.config import load_ros2_config

                raw = load_ros2_config(args.ros_params or robot.profile.name)
            bag = McapRecorder(args.record, robot, raw=raw)
            context.events.subscribe(bag, record=True)
            closers.append(bag.close)
        if host_port is not None:
            from vinum_bt.viz.dashboard import Dashboard

            dashboard = Dashboard(host=host_port[0], port=host_port[1], token=args.token, operator=operator)
            dashboard.start()
            context.events.subscribe(dashboard)
            print(f"dashboard: {dashboard.url}", file=sys.stderr)
        if args.foxglove is not None:
            from vinum_bt.viz.foxglove import FoxgloveLive

            fox_host, fox_port = parse_host_port(args.foxglove, 8766, "--foxglove")
            live = FoxgloveLive(robot, fox_host, fox_port, token=args.token)
            context.events.subscribe(live)
            closers.append(live.close)
            print(f"foxglove: {live.url}", file=sys.stderr)
        view = _live_view(args.view, operator)
        if view is not None:
            context.events.subscribe(view)
            closers.append(view.close)

        runner = Runner(root, context, rate_hz=args.rate, tree_name=spec.name, source=spec.source, meta=header, max_time=args.max_time)
        previous = {sig: signal.signal(sig, lambda *_: runner.request_stop()) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            result = runner.run()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    finally:
        failure = _close_all(closers, context.events.failure)
        if dashboard is not None and sys.exc_info()[0] is not None:
            dashboard.stop()
    _finish(args, spec.name, robot, events, result, out_dir)
    if failure is not None:
        print(f"vinum: error: {failure}; the robot was held and the mission stopped (exit {RECORD_EXIT_CODE})", file=sys.stderr)
    if dashboard is not None:
        if result.reason == "interrupted" or failure is not None:  # Ctrl-C already asked to quit; a lost record ends it
            dashboard.stop()
        else:
            _serve_until_interrupted(dashboard)
    return RECORD_EXIT_CODE if failure is not None else result.exit_code


def _close_all(closers: list[Callable[[], None]], failure: RecordError | None) -> RecordError | None:
    """Run every closer (last opened first); returns the first record failure, the run's own first."""
    for close in reversed(closers):
        try:
            close()
        except RecordError as exc:  # a record that cannot be finished is lost like one that cannot be written
            failure = failure or exc
    return failure


def _serve_until_interrupted(dashboard: Any) -> None:
    """Keep the dashboard serving the final state until Ctrl-C / SIGTERM."""
    print(f"the run has ended; the dashboard still shows it at {dashboard.url} (Ctrl-C to quit)", file=sys.stderr, flush=True)
    done = threading.Event()
    previous = {sig: signal.signal(sig, lambda *_: done.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not done.wait(0.5):
            pass
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        dashboard.stop()


def _finish(args: argparse.Namespace, tree_name: str, robot: Any, events: list, result: Any, out_dir: Path) -> None:
    """Print how the run ended and write the score, plot and report to ``out_dir``.

    The score is printed first; if ``out_dir`` cannot be written any more (checked at
    the start, so the disk filled up or the folder went away during the run), the files
    go to a fresh folder under the temporary directory, and the message names it.
    """
    from vinum_bt.cli.outputs import fallback_folder
    from vinum_bt.mission.report import write_report

    extra: dict[str, Any] = {"result": {"status": result.status.name, "reason": result.reason, "ticks": result.ticks, "duration_s": result.duration}}
    if result.fault:
        extra["result"]["error"] = result.fault
    print(f"{tree_name}: {result.status.name} ({result.reason}) after {result.ticks} ticks, {result.duration:.1f} s mission time")
    for headline in result.incomplete:
        print(headline)
    extra["result"]["incomplete"] = list(result.incomplete)
    score = robot.score() if args.robot == "sim" else None
    if score is not None:
        extra["score"] = score.to_dict()
        print(score.table())

    def write(folder: Path) -> None:
        if score is not None:
            score.write(folder)
        write_report(events, folder / "report.html", folder / "report.json", extra=extra)

    try:
        write(out_dir)
    except OSError as exc:
        fallback = fallback_folder(tree_name)
        write(fallback)
        print(f"vinum: error: cannot write the results to {out_dir} ({exc.strerror or exc}); written to {fallback} instead", file=sys.stderr)
        out_dir = fallback
    print(f"report: {out_dir / 'report.html'}")
    if result.fault:
        print(f"vinum: error: {result.fault} (the mission was stopped; a bug in that leaf, not in the tree file)", file=sys.stderr)
