"""The terminal view: the live tree, the mission's numbers and its last events (rich).

:class:`TerminalView` is an event-stream subscriber. On a terminal it keeps a
``rich.live.Live`` display up to date:

* the tree, each node with its status symbol and colour (``●`` running, ``✔``
  success, ``✘`` failure, ``·`` not ticked), the running path in bold with a ``▶``
  marker, each node's feedback message; subtrees that have not been ticked yet are
  folded to one line;
* the mission values (current vine, row heading, vines confirmed / visited / total,
  distance walked, detections), a progress bar over the row, and the last mission
  events.

Ticking is never slowed: the tick thread only appends the event to a queue; a
drawing thread folds the queue into a :class:`~vinum_bt.trial.TrialState` and
redraws when a new tick has arrived, at most ``max_fps`` times a second (so at most
at the tick rate). When stdout is not a terminal (CI, ``| tee``, a log file) it
prints plain lines instead: one per mission event, one per leaf status change, one
when the root finishes.

Operator keys (live view on a terminal, given the run's
:class:`~vinum_bt.mission.operator.Operator`): ``p`` pause, ``r`` resume, ``e``
e-stop, ``c`` clear the e-stop, ``y`` confirm and ``n`` skip the vine awaiting
confirmation (:data:`KEYS`). A reader thread puts the terminal in cbreak mode while
the view runs and restores it on close; the view's title line shows the operator
state and the keys.
"""

from __future__ import annotations

import select
import sys
import threading
from collections import deque
from typing import Any

from rich.console import Console, Group, RenderableType
from rich.live import Live
from rich.panel import Panel
from rich.progress_bar import ProgressBar
from rich.table import Table
from rich.text import Text
from rich.tree import Tree

from vinum_bt.events import Event
from vinum_bt.trial import TrialState

__all__ = ["TerminalView", "STATUS_STYLE", "KEYS", "apply_key"]

KEYS = {"p": "pause", "r": "resume", "e": "estop", "c": "clear_estop", "y": "confirm", "n": "skip"}


def apply_key(operator: Any, key: str) -> str:
    """Apply one operator key; returns what was done or why nothing was ('' for other keys)."""
    what = KEYS.get(key.lower())
    if what is None:
        return ""
    from vinum_bt.runner.operator import Decision

    try:
        operator.apply(Decision(what, who="terminal"))
    except ValueError as exc:
        return str(exc)
    return what


# status -> (symbol, style)
STATUS_STYLE: dict[str, tuple[str, str]] = {
    "RUNNING": ("●", "yellow"),
    "SUCCESS": ("✔", "green"),
    "FAILURE": ("✘", "red"),
    "INVALID": ("·", "grey50"),
}

_VINE_STYLE = {"pending": "white", "reached": "cyan", "pruned": "green", "skipped": "yellow", "failed": "red", "suspected_missing": "magenta"}


def _fmt(value: float | None, unit: str = "", digits: int = 1) -> str:
    return "–" if value is None else f"{value:.{digits}f}{unit}"


def draws_live(plain: bool | None, console: Console | None = None) -> bool:
    """Whether ``TerminalView(console, plain=plain)`` draws the live view (someone watches) rather than plain lines."""
    return (console or Console()).is_terminal if plain is None else not plain


class TerminalView:
    """Show a run in the terminal (see the module docstring).

    ``console`` defaults to a new stdout console; ``plain`` forces plain lines (True)
    or the live view (False); by default the live view is used on a terminal.
    ``max_fps`` caps redraws per second; ``events`` is how many mission events to show.
    """

    def __init__(self, console: Console | None = None, *, plain: bool | None = None, max_fps: float = 10.0, events: int = 8, operator: Any = None) -> None:
        self.console = console or Console()
        self.operator = operator
        self._keys_stop = threading.Event()
        self._key_note = ""
        self.plain = not draws_live(plain, self.console)
        self.state = TrialState(recent=events)
        self._period = 1.0 / max_fps
        self._queue: deque[Event] = deque()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._closed = False
        self._live: Live | None = None
        self._thread: threading.Thread | None = None
        self._last: dict[str, str] = {}

    # --- subscriber ---------------------------------------------------------------

    def __call__(self, event: Event) -> None:
        """Take one event (called on the tick thread; never blocks)."""
        if self._closed:
            return
        if self.plain:
            self._print_plain(event)
            return
        if self._thread is None:
            self._start()
        self._queue.append(event)
        if event.kind == "tick":
            self._wake.set()

    def close(self) -> None:
        """Draw the final state and stop (the last frame stays on screen)."""
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self._stopping.set()
            self._wake.set()
            self._thread.join()
        self._keys_stop.set()
        if self._live is not None:
            self._drain()
            self._live.update(self.render(), refresh=True)
            self._live.stop()

    # --- live mode ----------------------------------------------------------------

    def _start(self) -> None:
        self._live = Live(console=self.console, auto_refresh=False, transient=False, vertical_overflow="crop")
        self._live.start()
        self._thread = threading.Thread(target=self._draw_loop, name="vinum-tui", daemon=True)
        self._thread.start()
        if self.operator is not None and sys.stdin.isatty():
            threading.Thread(target=self._read_keys, name="vinum-keys", daemon=True).start()

    def _read_keys(self) -> None:
        import termios
        import tty

        fd = sys.stdin.fileno()
        saved = termios.tcgetattr(fd)
        try:
            tty.setcbreak(fd)
            while not self._keys_stop.is_set():
                if select.select([fd], [], [], 0.2)[0]:
                    self._key_note = apply_key(self.operator, sys.stdin.read(1)) or self._key_note
        finally:
            termios.tcsetattr(fd, termios.TCSADRAIN, saved)

    def _drain(self) -> None:
        while self._queue:
            self.state.feed(self._queue.popleft())

    def _draw_loop(self) -> None:
        assert self._live is not None
        while not self._closed:
            self._wake.wait()
            self._wake.clear()
            if self._closed:
                break
            self._drain()
            self._live.update(self.render(), refresh=True)
            self._stopping.wait(self._period)  # at most max_fps redraws; ticks keep queueing

    # --- plain mode ---------------------------------------------------------------

    def _print_plain(self, event: Event) -> None:
        self.state.feed(event)
        state = self.state
        if event.kind == "tree":
            self.console.print(f"tree {(state.tree or {}).get('tree_name')!r}: {len(state.nodes)} nodes", markup=False, highlight=False, soft_wrap=True)
            return
        if event.kind == "mission":
            self.console.print(f"[{state.events[-1]['t']:8.2f}] {state.events[-1]['text']}", markup=False, highlight=False, soft_wrap=True)
            return
        for node_id, info in state.nodes.items():
            status = state.statuses.get(node_id, "INVALID")
            if info.get("children") or status == self._last.get(node_id, "INVALID"):
                self._last[node_id] = status
                continue
            self._last[node_id] = status
            if status != "INVALID":
                feedback = state.feedback.get(node_id) or ""
                tail = f" — {feedback}" if feedback else ""
                self.console.print(f"[{state.t:8.2f}] {status:<7} {state.paths[node_id]}{tail}", markup=False, highlight=False, soft_wrap=True)
        if state.status in ("SUCCESS", "FAILURE"):
            self.console.print(f"[{state.t:8.2f}] tree {state.status} after {state.seq} ticks", markup=False, highlight=False, soft_wrap=True)

    # --- drawing ------------------------------------------------------------------

    def render(self) -> RenderableType:
        """The view of the current state (what the live display shows)."""
        state = self.state
        if state.tree is None:
            return Text("waiting for the tree…", style="grey50")
        symbol, style = STATUS_STYLE.get(state.status, ("?", "white"))
        title = Text.assemble(
            (f"{state.tree['tree_name']}  ", "bold"),
            (f"{symbol} {state.status}", style),
            (f"   tick {state.seq}   t {state.t:.1f} s", "grey70"),
        )
        op = state.mission.get("operator")
        if self.operator is not None and isinstance(op, dict) and state.status not in ("SUCCESS", "FAILURE"):
            mode = "E-STOPPED" if op.get("estopped") else "PAUSED" if op.get("paused") else "running"
            ask = f"  prune vine {op['waiting_for']}? y/n" if op.get("waiting_for") is not None else ""
            title.append(
                f"   [{mode}{ask}]  keys: p pause r resume e e-stop c clear y confirm n skip  {self._key_note}", style="bold magenta" if mode != "running" or ask else "grey50"
            )
        side = Table.grid(padding=(0, 0))
        side.add_row(self._mission_table())
        side.add_row(self._progress())
        side.add_row(self._events())
        body = Table.grid(expand=True, padding=(0, 1))
        body.add_column(ratio=3)
        body.add_column(ratio=2)
        body.add_row(Panel(self._tree(), title="tree", title_align="left", border_style="grey37"), side)
        return Group(title, body)

    def _label(self, node_id: str) -> Text:
        info = self.state.nodes[node_id]
        status = self.state.statuses.get(node_id, "INVALID")
        symbol, style = STATUS_STYLE.get(status, ("?", "white"))
        running = status == "RUNNING"
        label = Text()
        label.append(f"{symbol} ", style=style)
        label.append(self.state.labels[node_id], style=f"bold {style}" if running else ("grey62" if status == "INVALID" else style))
        if info.get("type") and info["type"] != self.state.labels[node_id]:
            label.append(f"  {info['type']}", style="grey50 italic")
        feedback = self.state.feedback.get(node_id) or ""
        if feedback and status != "INVALID":
            label.append(f"  {feedback}", style="grey70")
        if running:
            label.append("  ◀", style="bold yellow")
        return label

    def _tree(self) -> Tree:
        state = self.state
        root_id = next((i for i, n in state.nodes.items() if n.get("parent") is None), None)
        tree = Tree(self._label(root_id) if root_id else Text("(empty)"), guide_style="grey37")

        def add(parent: Tree, node_id: str, depth: int) -> None:
            for child in state.nodes[node_id].get("children") or ():
                if child not in state.nodes:
                    continue
                branch = parent.add(self._label(child))
                grand = state.nodes[child].get("children") or ()
                if grand and state.statuses.get(child, "INVALID") == "INVALID" and depth >= 1:
                    branch.add(Text(f"… {_count(state.nodes, child)} nodes not ticked yet", style="grey42"))
                else:
                    add(branch, child, depth + 1)

        if root_id:
            add(tree, root_id, 0)
        return tree

    def _mission_table(self) -> Table:
        s = self.state.summary
        table = Table.grid(padding=(0, 1))
        table.add_column(style="grey70", justify="right")
        table.add_column()
        table.add_row("current vine", str(s.get("current_vine")) if s.get("current_vine") is not None else "–")
        table.add_row("row heading", _fmt(s.get("row_heading_deg"), "°"))
        table.add_row("vines", f"{s.get('confirmed', 0)} confirmed · {s.get('visited', 0)} visited · {s.get('total', 0)} total")
        table.add_row("pruned", str(s.get("pruned", 0)))
        table.add_row("walked", _fmt(s.get("distance_m"), " m"))
        table.add_row("detections", str(s.get("detections", 0)))
        active = s.get("active") or []
        leaves = ", ".join(path.rsplit("/", 1)[-1] for path in active)  # the leaf's name first: a long path would hide it
        table.add_row("running", Text(leaves or "–", style="bold yellow" if active else ""))
        return table

    def _progress(self) -> Table:
        s = self.state.summary
        grid = Table.grid(padding=(0, 1))
        grid.add_column(style="grey70")
        grid.add_column(width=28)
        grid.add_column()
        if s.get("row_length_m"):
            note = f"{_fmt(max(0.0, s['along_m'] or 0.0))} / {_fmt(s['row_length_m'])} m"
        else:
            note = f"{s.get('visited', 0)}/{s.get('total', 0)} vines"
        grid.add_row("row", ProgressBar(total=1.0, completed=s.get("progress", 0.0), width=28), note)
        vines = Text()
        for vine in self.state.vines:
            vines.append(f"{vine['id']} ", style=_VINE_STYLE.get(str(vine.get("status")), "white"))
        if self.state.vines:
            grid.add_row("vines", vines, "")
        return grid

    def _events(self) -> Panel:
        table = Table.grid(padding=(0, 1))
        table.add_column(style="grey50", justify="right")
        table.add_column()
        for event in self.state.recent:
            style = {"error": "red", "warning": "yellow"}.get(event.get("level", ""), "")
            table.add_row(f"{event['t']:.1f}", Text(event["text"], style=style, overflow="ellipsis", no_wrap=True))
        if not self.state.recent:
            table.add_row("", Text("no mission events yet", style="grey50"))
        return Panel(table, title="last events", title_align="left", border_style="grey37")


def _count(nodes: dict[str, dict[str, Any]], node_id: str) -> int:
    """How many nodes are below ``node_id``."""
    children = [c for c in nodes[node_id].get("children") or () if c in nodes]
    return len(children) + sum(_count(nodes, c) for c in children)
