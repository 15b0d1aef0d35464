"""`vinum replay LOG --btlog`: a vinum trial written in the FileLogger2 format BT.CPP itself writes.

The reference is a ``.btlog`` written by BT.CPP's own ``FileLogger2`` (exposed by
``behaviortreepy`` as ``FileLogger``) for the same tree: both files must parse the
same way, name the same nodes with the same uids, and end each node in the same
status.
"""

from __future__ import annotations

import datetime as dt
import struct
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import behaviortreepy as bt
import pytest
from test_tree_support import make_context

from vinum_bt.cli import main
from vinum_bt.runner.log import JsonlRecorder
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree

TREE = """<root BTCPP_format="4" main_tree_to_execute="Trial">
  <BehaviorTree ID="Trial">
    <Sequence name="Trial">
      <Fallback name="Choose">
        <AlwaysFailure name="No"/>
        <AlwaysSuccess name="Yes"/>
      </Fallback>
      <Inverter name="Not">
        <AlwaysFailure name="Nope"/>
      </Inverter>
      <ForceSuccess name="Anyway">
        <AlwaysFailure name="Oops"/>
      </ForceSuccess>
      <RetryUntilSuccessful name="Again" num_attempts="2">
        <AlwaysSuccess name="Fine"/>
      </RetryUntilSuccessful>
    </Sequence>
  </BehaviorTree>
</root>
"""


def parse_btlog(data: bytes) -> tuple[bytes, ET.Element, int, list[tuple[int, int, int]]]:
    """FileLogger2's layout: magic + protocol, int32 XML size, XML, int64 start, 9-byte transitions."""
    magic, data = data[:19], data[19:]
    (size,) = struct.unpack("<i", data[:4])
    xml, data = ET.fromstring(data[4 : 4 + size]), data[4 + size :]
    (start,) = struct.unpack("<q", data[:8])
    data = data[8:]
    assert len(data) % 9 == 0
    records = [(int.from_bytes(data[i : i + 6], "little"), int.from_bytes(data[i + 6 : i + 8], "little"), data[i + 8]) for i in range(0, len(data), 9)]
    return magic, xml, start, records


def _nodes(xml: ET.Element) -> list[tuple[str, str, int]]:
    tree = xml.find("BehaviorTree")
    return [(e.tag, e.get("name"), int(e.get("_uid"))) for e in tree.iter() if e is not tree]


def _final(records: list[tuple[int, int, int]]) -> dict[int, int]:
    """Each uid's last status other than IDLE (BT.CPP resets finished nodes to IDLE)."""
    final: dict[int, int] = {}
    for _, uid, status in records:
        if status != 0:
            final[uid] = status
    return final


def test_btlog_of_a_vinum_trial_has_btcpps_own_format_and_content(tmp_path: Path) -> None:
    factory = bt.BehaviorTreeFactory()
    tree = factory.create_tree_from_text(TREE)
    logger = bt.FileLogger(tree, str(tmp_path / "btcpp.btlog"))
    assert tree.tick_while_running(1) == bt.NodeStatus.SUCCESS
    time.sleep(0.2)  # FileLogger2 writes from its own thread every 10 ms, and drops what is queued at exit
    logger.flush()
    del logger
    reference = parse_btlog((tmp_path / "btcpp.btlog").read_bytes())

    (tmp_path / "trial.xml").write_text(TREE)
    spec = load_tree(tmp_path / "trial.xml")
    context = make_context()
    recorder = JsonlRecorder(tmp_path / "trial.jsonl", {"tree": spec.name})
    context.events.subscribe(recorder)
    Runner(build_tree(spec, context), context, rate_hz=1000.0, tree_name=spec.name).run(max_ticks=20)
    recorder.close()
    assert main(["replay", str(tmp_path / "trial.jsonl"), "--btlog", str(tmp_path / "vinum.btlog")]) == 0
    ours = parse_btlog((tmp_path / "vinum.btlog").read_bytes())

    assert ours[0] == reference[0] == b"BTCPP4-FileLogger2\x01"
    assert _nodes(ours[1]) == _nodes(reference[1])  # same node types, names and uids as BT.CPP gives them
    assert abs(ours[2] - reference[2]) < 3_600_000_000  # both start at the trial's wall-clock time (usec)
    assert _final(ours[3]) == _final(reference[3])  # every node ends as it does in BT.CPP
    assert len(_final(ours[3])) == len(_nodes(ours[1]))
    assert dt.datetime.fromtimestamp(ours[2] / 1e6, dt.UTC).year >= 2024


def test_btlog_needs_the_btlog_suffix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "trial.xml").write_text(TREE)
    spec = load_tree(tmp_path / "trial.xml")
    context = make_context()
    recorder = JsonlRecorder(tmp_path / "trial.jsonl", {"tree": spec.name})
    context.events.subscribe(recorder)
    Runner(build_tree(spec, context), context, rate_hz=1000.0).run(max_ticks=5)
    recorder.close()
    assert main(["replay", str(tmp_path / "trial.jsonl"), "--btlog", str(tmp_path / "out.log")]) == 2
    assert "must end in .btlog" in capsys.readouterr().err
