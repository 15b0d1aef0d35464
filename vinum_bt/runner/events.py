"""The event stream: one ordered stream of events per run, and its subscribers.

Every watcher of a run subscribes here: viewers (the terminal view, the web
dashboard, Foxglove) and must-deliver records (the JSONL trial log, the MCAP
recorder, the per-vine ledger). The events themselves are defined below the leaves,
in :mod:`vinum_bt.events`. Subscribers are called synchronously on the tick thread,
so they must be quick: slow consumers (a browser) put events on their own bounded
queue and drop when it is full.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from vinum_bt.errors import RecordError
from vinum_bt.events import Event

__all__ = ["EventStream", "Subscriber"]


Subscriber = Callable[[Event], None]


def _name_of(subscriber: Subscriber) -> str:
    return getattr(subscriber, "__qualname__", None) or type(subscriber).__name__


class EventStream:
    """A synchronous publish/subscribe hub for one run's events.

    ``publish`` calls every subscriber in subscription order. Two kinds exist:

    * **viewers** (the default): best-effort. A viewer that raises is dropped with a
      warning on stderr (kept on ``errors``), so a broken viewer can never stop the
      mission;
    * **must-deliver records** (``subscribe(..., record=True)``: the ledger, the trial
      log, the MCAP recorder). One that raises is dropped too, its
      :class:`~vinum_bt.errors.RecordError` is kept on ``failure`` (the first one), and
      every ``on_failure`` callback runs at once: the runner holds the robot and stops
      the mission (``vinum run`` exits 3).
    """

    def __init__(self) -> None:
        self._subscribers: list[tuple[Subscriber, bool]] = []
        self.errors: list[str] = []
        self.failure: RecordError | None = None
        self._on_failure: list[Callable[[RecordError], None]] = []

    def subscribe(self, subscriber: Subscriber, *, record: bool = False) -> Callable[[], None]:
        """Add ``subscriber`` (a must-deliver one when ``record``); returns a function that removes it again."""
        entry = (subscriber, record)
        self._subscribers.append(entry)

        def unsubscribe() -> None:
            if entry in self._subscribers:
                self._subscribers.remove(entry)

        return unsubscribe

    def on_failure(self, callback: Callable[[RecordError], None]) -> None:
        """Call ``callback`` with the error when a must-deliver record fails (or :meth:`fail` is called)."""
        self._on_failure.append(callback)

    def fail(self, error: RecordError) -> None:
        """Report a failed must-deliver record (from a subscriber, or a leaf writing the ledger)."""
        if self.failure is None:
            self.failure = error
        for callback in list(self._on_failure):
            callback(error)

    def publish(self, event: Event) -> None:
        """Hand ``event`` to every subscriber."""
        for entry in list(self._subscribers):
            subscriber, record = entry
            try:
                subscriber(event)
            except Exception as exc:  # a viewer bug must not stop the robot; a lost record must
                if entry in self._subscribers:
                    self._subscribers.remove(entry)
                if record:
                    error = exc if isinstance(exc, RecordError) else RecordError(f"the record of {_name_of(subscriber)}", "?", exc)
                    self.errors.append(str(error))
                    self.fail(error)
                else:
                    message = f"{_name_of(subscriber)}: {exc!r}"
                    self.errors.append(message)
                    print(f"vinum: warning: viewer {message}; it is dropped, the mission goes on", file=sys.stderr)
