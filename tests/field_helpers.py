"""Shared helpers of the field tests: run the mission tree with a ledger and an operator."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from vinum_bt.mission.ledger import Ledger, RowLedger
from vinum_bt.mission.operator import OperatorJournal
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree

FIELD = Path(__file__).parent / "fixtures" / "field"
SHORT_ROW = FIELD / "short_row.yaml"


def run_mission(robot: Any, ledger_path: Path, *, params: dict | None = None, resume: bool = False, on_event=None, max_time: float = 400.0, speed: float | None = None):
    """Run vineyard_row on ``robot`` with a ledger (paced at ``speed`` x real time); returns (result, mission events, records, ledger history)."""
    context = MissionContext(robot=robot, speed=speed)
    operator = context.operator
    context.events.subscribe(OperatorJournal(operator, context))
    ledger = Ledger.open(ledger_path, tree="vineyard_row", profile=robot.profile.name, resume=resume)
    row = RowLedger(ledger)
    context.services["ledger"] = row
    context.events.subscribe(row)
    events: list = []
    context.events.subscribe(lambda e: events.append(e) if e.kind == "mission" else None)
    if on_event is not None:
        context.events.subscribe(lambda e: on_event(e, operator))
    root = build_tree(load_tree("vineyard_row", params=params or {}), context)
    try:
        result = Runner(root, context, rate_hz=10.0, max_time=max_time).run()
        return result, events, ledger.records(), ledger.history()
    finally:
        ledger.close()


def pruned_entries(history: list[dict]) -> dict[int, int]:
    """How many 'pruned' status entries the journal holds per ledger vine."""
    counts: dict[int, int] = {}
    for h in history:
        if h["kind"] == "status" and h["status"] == "pruned":
            counts[h["vine_id"]] = counts.get(h["vine_id"], 0) + 1
    return counts
