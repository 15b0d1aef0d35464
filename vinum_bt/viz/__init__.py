"""Watching a trial: live and replayed views that read only the event stream.

* :mod:`vinum_bt.trial` folds events into viewer frames (one implementation of
  every derived fact: statuses, vines, counters, row progress, path);
* :mod:`vinum_bt.viz.tui` is the terminal view (rich), or plain log lines;
* :mod:`vinum_bt.viz.dashboard` is the web dashboard (one page over a WebSocket),
  live or replaying a recorded log.
"""
