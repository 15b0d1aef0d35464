"""The terminal view: statuses in a recorded rich console, plain lines off a terminal."""

from __future__ import annotations

import io

from fixtures.viz.trial import run_trial
from rich.console import Console

from vinum_bt.events import TickEvent
from vinum_bt.viz.tui import TerminalView


def _line_of(text: str, name: str) -> str:
    return next(line for line in text.splitlines() if f" {name} " in f"{line} " or f" {name}\u00a0" in line)


def _view_at(events, seq: int) -> TerminalView:
    view = TerminalView(Console(width=150, record=True, file=io.StringIO(), force_terminal=True), plain=False)
    for event in events:
        if isinstance(event, TickEvent) and event.seq > seq:
            break
        view.state.feed(event)
    return view


def test_mid_run_the_running_path_and_finished_leaves_show_their_status() -> None:
    _, events = run_trial()
    # tick 12: Search and FitRow done, vine 0 being approached
    view = _view_at(events, 12)
    view.console.print(view.render())
    text = view.console.export_text()
    assert "● RUNNING" in text and "tick 12" in text
    assert "✔ Search" in _line_of(text, "Search") and "4 trunks seen" in text
    assert "✔ FitRow" in _line_of(text, "FitRow")
    assert "● Row" in _line_of(text, "Row") and "● Vine0" in _line_of(text, "Vine0")
    approach = _line_of(text, "Approach")
    assert "● Approach" in approach and "m to go" in approach and "◀" in approach
    # vines not reached yet are folded, not drawn as finished
    assert "✔ Vine1" not in text and "nodes not ticked yet" in text
    assert "4 confirmed · 0 visited · 4 total" in text
    assert "Approach" in _line_of(text, "running")  # the running leaf's name, never cut off behind its path


def test_the_live_view_ends_on_the_final_state() -> None:
    console = Console(width=150, record=True, file=io.StringIO(), force_terminal=True)
    view = TerminalView(console, plain=False)
    result, _ = run_trial(view)
    view.close()
    text = console.export_text()
    final = text[text.rindex("test_row") :]
    assert "✔ SUCCESS" in final and f"tick {result.ticks}" in final
    assert "✘" not in final and "●" not in final
    assert "4 confirmed · 4 visited · 4 total" in final
    assert "Vine 2 skipped: out of reach" in final


def test_redraws_never_outnumber_ticks_and_happen_off_the_tick_thread() -> None:
    import threading

    console = Console(width=150, record=True, file=io.StringIO(), force_terminal=True)
    view = TerminalView(console, plain=False)
    threads: list[str] = []
    render = view.render

    def counting_render():
        threads.append(threading.current_thread().name)
        return render()

    view.render = counting_render  # type: ignore[method-assign]
    result, _ = run_trial(view)
    view.close()
    assert 1 <= len(threads) <= result.ticks + 1
    assert threads.count(threading.main_thread().name) == 1  # only the final frame, from close()


def test_plain_lines_when_not_a_terminal() -> None:
    out = io.StringIO()
    view = TerminalView(Console(file=out, width=200))
    assert view.plain
    run_trial(view)
    view.close()
    lines = out.getvalue().splitlines()
    assert lines[0] == "tree 'test_row': 16 nodes"
    assert any("RUNNING Mission/Search" in line for line in lines)
    assert any("SUCCESS Mission/Row/Vine2/Prune — skipped: out of reach" in line for line in lines)
    assert any("Vine 3 confirmed at (6.00, 1.00)" in line for line in lines)
    assert lines[-2].endswith("tree SUCCESS after 85 ticks")
    assert lines[-1].endswith("Run ended: SUCCESS (success) after 85 ticks")
    assert not any("\x1b[" in line for line in lines)
