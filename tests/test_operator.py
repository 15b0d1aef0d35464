"""Operator controls: pause/e-stop hold the mission; confirmations are answered once."""

from __future__ import annotations

import threading

import pytest

from vinum_bt.runner.operator import Decision, Operator


def test_pause_and_estop_both_hold_until_cleared() -> None:
    op = Operator()
    assert not op.holding
    op.pause()
    assert op.holding and op.paused
    op.estop()
    op.resume()
    assert op.holding and op.estopped and not op.paused
    op.clear_estop()
    assert not op.holding


def test_confirmation_answers_the_open_request_once() -> None:
    op = Operator()
    seen: list[Decision] = []
    op.listen(seen.append)
    op.ask(7)
    assert op.waiting_for == 7
    assert op.take_answer(7) is None
    op.answer("confirm")  # no vine named: answers the open request
    decision = op.take_answer(7)
    assert decision is not None and decision.what == "confirm" and decision.vine_id == 7
    assert op.waiting_for is None and op.take_answer(7) is None
    assert [d.what for d in seen] == ["confirm"] and seen[0].vine_id == 7


def test_answers_without_a_request_and_unknown_inputs_are_refused() -> None:
    op = Operator()
    with pytest.raises(ValueError, match="nothing is waiting"):
        op.answer("skip")
    with pytest.raises(ValueError, match="unknown operator input 'jump'"):
        op.apply(Decision("jump"))


def test_inputs_from_other_threads_are_seen_by_the_tick_thread() -> None:
    op = Operator()
    op.ask(3)
    worker = threading.Thread(target=lambda: (op.pause("dashboard"), op.answer("skip", 3, "dashboard")))
    worker.start()
    worker.join()
    assert op.paused
    decision = op.take_answer(3)
    assert decision.what == "skip" and decision.who == "dashboard"
