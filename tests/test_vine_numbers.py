"""One vine number, along the row, everywhere a person reads a vine.

The clustering filter numbers vines as it confirms them, nearest the robot first, so
#1 is the row's first vine; the report, the ledger, the events and the simulator's
score (whose "skipped" lists name vines by the same numbers) all use that number.
"""

from __future__ import annotations

import json

import pytest

from vinum_bt.cli import main
from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.mission.ledger import Ledger
from vinum_bt.types import TrunkDetection


def _frame(xs: list[float], stamp: float) -> list[TrunkDetection]:
    return [TrunkDetection(stamp, x, 0.0, 0.0) for x in xs]


def test_vines_confirmed_together_are_numbered_from_the_robot_along_the_row() -> None:
    cluster = ClusterFilter(0.3, 2)
    scrambled = [0.0, 0.8, 1.6, 4.0, 2.4, 3.2]  # the camera's order, not the row's
    for k in range(3):
        updates = cluster.update_many(_frame(scrambled, float(k)), viewpoint=(-1.0, -0.8))
    assert [round(t.x, 6) for t in cluster.confirmed()] == sorted(scrambled)
    assert [t.id for t in cluster.confirmed()] == [1, 2, 3, 4, 5, 6]
    assert {cluster.track(u.track_id).id for u in updates} == {1, 2, 3, 4, 5, 6}
    cluster.update_many(_frame([5.6, 4.8], 3.0), viewpoint=(1.5, -0.8))  # farther ones, seen later
    assert [t.id for t in cluster.tracks()] == [1, 2, 3, 4, 5, 6, 0, 0]  # not vines yet: no number
    for k in range(2):
        cluster.update_many(_frame([5.6, 4.8], 4.0 + k), viewpoint=(1.5, -0.8))
    assert [(t.id, round(t.x, 6)) for t in cluster.confirmed()][6:] == [(7, 4.8), (8, 5.6)]
    assert cluster.last_id == 8


@pytest.mark.slow
def test_report_ledger_events_and_score_name_each_vine_by_its_place_in_the_row(tmp_path, capsys) -> None:
    out, log, ledger = tmp_path / "out", tmp_path / "trial.jsonl", tmp_path / "row.sqlite"
    assert main(["run", "--view", "none", "--out", str(out), "--log", str(log), "--ledger", str(ledger)]) == 0
    vines = json.loads((out / "report.json").read_text())["vines"]
    assert [v["id"] for v in sorted(vines, key=lambda v: v["x"])] == list(range(1, 9))
    records = Ledger.read(ledger)
    assert [r.id for r in sorted(records, key=lambda r: r.x)] == list(range(1, 9))
    events = [json.loads(line) for line in log.read_text().splitlines()[1:]]
    confirmed = [e["data"]["vine_id"] for e in events if e.get("name") == "vine_confirmed"]
    assert confirmed == sorted(confirmed)
    arrivals = json.loads((out / "score.json").read_text())["arrivals"]
    assert len(arrivals) == 8
    assert all(a["requested_id"] == a["vine_number"] for a in arrivals)  # the mission's #k is the row's k-th vine
