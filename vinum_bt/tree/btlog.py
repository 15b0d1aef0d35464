"""Write a recorded trial as BehaviorTree.CPP's FileLogger2 ``.btlog`` (the format Groot2 replays; untested there).

``vinum replay LOG --btlog OUT.btlog`` uses :func:`write_btlog`. The format is the one
``BT::FileLogger2`` writes (BT.CPP 4.x, ``bt_file_logger_v2.cpp``):

* ``BTCPP4-FileLogger2`` and the protocol byte ``1``;
* a little-endian int32 N and N bytes of XML: the tree, each node with its ``_uid``
  (numbered 1, 2, ... in depth-first order, as BT.CPP numbers a tree it creates),
  and a ``<TreeNodesModel>`` of the nodes that are not BT.CPP's own;
* a little-endian int64: the trial's start, microseconds since the epoch;
* one 9-byte record per status change: 6 bytes of microseconds since the start, 2
  bytes node uid, 1 byte status (IDLE 0, RUNNING 1, SUCCESS 2, FAILURE 3).

The tree is the one the trial log's ``tree`` event records: the expanded tree as it
ran, so subtrees are inlined, nodes are called by the last part of their py_trees
name, and composites and decorators by their BT.CPP names
(:mod:`~vinum_bt.tree.btcpp`; a py_trees decorator BT.CPP lacks keeps its class
name). The log records py_trees class names only, so a sequence or selector without
memory appears as ``Sequence`` / ``Fallback``, not as its reactive form. Status
changes are those between the log's ticks (py_trees ``INVALID`` is BT.CPP's
``IDLE``); what happened inside one tick is not in the log.
"""

from __future__ import annotations

import datetime as dt
import struct
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from py_trees.ports import CONST_PREFIX, decode_const_value

from vinum_bt.errors import Position, VinumError
from vinum_bt.events import Event, NodeInfo, TickEvent, TreeEvent
from vinum_bt.tree.btcpp import BUILTIN_LEAVES, CONTROLS, DECORATOR_TYPES
from vinum_bt.tree.kinds import COMPOSITES, DECORATORS

__all__ = ["write_btlog", "BTLOG_MAGIC", "BTLOG_STATUS"]

BTLOG_MAGIC = b"BTCPP4-FileLogger2\x01"
BTLOG_STATUS = {"INVALID": 0, "RUNNING": 1, "SUCCESS": 2, "FAILURE": 3}

# py_trees class (or leaf type) -> BT.CPP tag; memory flags are not in the log, so the plain forms.
_TAGS: dict[str, str] = {
    **{COMPOSITES[vinum].cls.__name__: tag for tag, (vinum, fixed) in CONTROLS.items() if fixed.get("memory", True)},
    **{DECORATORS[vinum].cls.__name__: tag for tag, vinum in DECORATOR_TYPES.items()},
    **{vinum: tag for tag, vinum in BUILTIN_LEAVES.items()},
}


def _port_text(key: str) -> str:
    """A port as BT.CPP writes it: the literal, or the blackboard key in braces."""
    return decode_const_value(key) if CONST_PREFIX in key else "{" + key.lstrip("/") + "}"


def _xml(tree: TreeEvent) -> tuple[bytes, dict[str, int]]:
    """The XML of the tree event and each node id's uid."""
    uids = {node.id: i + 1 for i, node in enumerate(tree.nodes)}
    by_id = {node.id: node for node in tree.nodes}
    root = ET.Element("root", {"BTCPP_format": "4"})
    behavior_tree = ET.SubElement(root, "BehaviorTree", {"ID": tree.tree_name or "trial", "_fullpath": ""})
    model = ET.Element("TreeNodesModel")
    declared: set[str] = set()

    def add(node: NodeInfo, parent: ET.Element) -> None:
        tag = _TAGS.get(node.type, node.type)
        ports = {p: _port_text(v) for p, v in node.ports.items()} if tag == node.type else {}
        attrs = {"name": node.name.rsplit(".", 1)[-1], **ports, "_uid": str(uids[node.id])}
        element = ET.SubElement(parent, tag, attrs)
        if tag == node.type and tag not in declared:  # not one of BT.CPP's own nodes: declare it
            declared.add(tag)
            entry = ET.SubElement(model, "Decorator" if node.children else "Action", {"ID": tag})
            for port in node.ports:
                ET.SubElement(entry, "inout_port", {"name": port})
        for child in node.children:
            add(by_id[child], element)

    tops = [n for n in tree.nodes if n.parent is None]
    if len(tops) != 1:
        raise VinumError(f"the trial log's tree event has {len(tops)} roots, not one", where=Position("tree event"))
    add(tops[0], behavior_tree)
    root.append(model)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode").encode(), uids


def _start_usec(header: dict[str, Any]) -> int:
    try:
        started = dt.datetime.fromisoformat(str(header.get("started", "")))
    except ValueError:
        return 0
    return int(started.timestamp() * 1_000_000)


def write_btlog(header: dict[str, Any], events: Sequence[Event], path: Path) -> int:
    """Write the trial (a read trial log) to ``path`` as FileLogger2; returns the number of transitions."""
    if path.suffix != ".btlog":
        raise VinumError(f"{path} must end in .btlog (BT.CPP's FileLogger2 insists)", where=Position(str(path)), hint="e.g. --btlog trial.btlog")
    tree = next((e for e in events if isinstance(e, TreeEvent)), None)
    if tree is None:
        raise VinumError("the trial log has no tree event", hint="record the trial again with `vinum run --log`")
    xml_bytes, uids = _xml(tree)
    ticks = [e for e in events if isinstance(e, TickEvent)]
    first_t = ticks[0].t if ticks else 0.0
    records = bytearray()
    last: dict[str, str] = {node.id: "INVALID" for node in tree.nodes}
    for tick in ticks:
        usec = max(0, round((tick.t - first_t) * 1_000_000))
        for status in tick.nodes:
            if status.id in uids and last.get(status.id) != status.status:
                last[status.id] = status.status
                records += usec.to_bytes(6, "little") + uids[status.id].to_bytes(2, "little")
                records += bytes([BTLOG_STATUS.get(status.status, 0)])
    data = BTLOG_MAGIC + struct.pack("<i", len(xml_bytes)) + xml_bytes + struct.pack("<q", _start_usec(header)) + records
    try:
        path.write_bytes(data)
    except OSError as exc:
        raise VinumError(f"cannot write {path}: {exc.strerror}", where=Position(str(path))) from None
    return len(records) // 9
