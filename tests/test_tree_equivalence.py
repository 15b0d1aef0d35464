"""A tree means the same however it was written: YAML, by hand in py_trees, or BT.CPP XML."""

from __future__ import annotations

import re
from pathlib import Path

import py_trees
import pytest
from py_trees.common import ParallelPolicy
from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml
from py_trees.ports import CONST_PREFIX
from py_trees.ports_utils import strip_trailing_uuid4
from test_tree_support import make_context

from behaviours.common import CheckValue, Fail, Running, SetValue, Wait
from vinum_bt.tree import build_tree, load_tree, to_xml, to_yaml
from vinum_bt.tree.btcpp_nodes import Retry
from vinum_bt.tree.builder import node_factories

_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")
GOOD = Path(__file__).parent / "fixtures" / "tree" / "good"
TREES = Path(__file__).parent.parent / "trees"


def _statuses(root: py_trees.behaviour.Behaviour, context, max_ticks: int = 40) -> list[tuple[str, ...]]:
    """Tick until the root is done; each tick's statuses of all nodes (by name), the clock moving 0.1 s."""
    history = []
    for _ in range(max_ticks):
        root.tick_once()
        history.append(tuple(f"{strip_trailing_uuid4(n.name)}={n.status.name}" for n in root.iterate()))
        if root.status != py_trees.common.Status.RUNNING:
            break
        context.adapter.clock.t += 0.1
    return history


def _hand_built(context) -> py_trees.behaviour.Behaviour:
    """fixtures/tree/good/ticks.yaml, written directly against the py_trees API."""

    def leaf(cls, name, remappings):
        node = cls(name=name, context=context)
        node.setup_ports(port_remappings=remappings, subtree_namespace="/")
        return node

    seq = py_trees.composites.Sequence
    return seq(
        "Root",
        memory=True,
        children=[
            leaf(SetValue, "Root.Prepare", {"value": f"/{CONST_PREFIX}2", "output": "/count"}),
            py_trees.composites.Selector(
                "Root.Choose",
                memory=True,
                children=[
                    leaf(CheckValue, "Root.Choose.IsThree", {"value": "/count", "expected": f"/{CONST_PREFIX}3"}),
                    leaf(Wait, "Root.Choose.Pause", {"duration": f"/{CONST_PREFIX}0__DOT__3"}),
                ],
            ),
            py_trees.composites.Parallel(
                "Root.Both",
                policy=ParallelPolicy.SuccessOnOne(),
                children=[
                    leaf(Running, "Root.Both.Forever", {}),
                    leaf(Wait, "Root.Both.Short", {"duration": f"/{CONST_PREFIX}0__DOT__2"}),
                ],
            ),
            py_trees.decorators.Inverter("Root.Not", child=leaf(Fail, "Root.Not.Nope", {})),
            Retry(  # the tree language's retry: py_trees' own, ticked as BT.CPP ticks it
                "Root.Again",
                num_failures=2,
                child=seq(
                    "Root.Again.Try",
                    memory=False,
                    children=[
                        leaf(Wait, "Root.Again.Try.Tick", {"duration": f"/{CONST_PREFIX}0__DOT__1"}),
                        leaf(Fail, "Root.Again.Try.Boom", {}),
                    ],
                ),
            ),
        ],
    )


def test_yaml_tree_ticks_like_the_same_tree_built_by_hand() -> None:
    yaml_ctx, hand_ctx = make_context(), make_context()
    from_yaml = _statuses(build_tree(load_tree(GOOD / "ticks.yaml"), yaml_ctx), yaml_ctx)
    by_hand = _statuses(_hand_built(hand_ctx), hand_ctx)
    assert from_yaml == by_hand
    assert len(from_yaml) > 5 and from_yaml[-1][-1] == "Root=FAILURE"  # it really ran through the tree


def describe(root: py_trees.behaviour.Behaviour) -> list[tuple]:
    """Structure, names, types, and every port's resolved key (literals by their value)."""
    nodes = []
    for node in root.iterate():
        ports = {}
        if getattr(node, "_blackboard_client", None) is not None:
            for port in [*node.input_ports(), *node.output_ports()]:
                key = node._get_blackboard_key(port)
                if "__const" in key:
                    ports[port] = ("literal", node.blackboard_client.get(port))
                else:
                    ports[port] = _UUID.sub("<id>", key)  # unwired ports live under the node's own id
        params = {k: getattr(node, k) for k in ("num_failures", "memory") if hasattr(node, k)}
        nodes.append((type(node).__name__, strip_trailing_uuid4(node.name), ports, params, [strip_trailing_uuid4(c.name) for c in node.children]))
    return nodes


def _parse_with_py_trees(xml_text: str, tmp_path: Path, spec) -> py_trees.behaviour.Behaviour:
    path = tmp_path / "tree.xml"
    path.write_text(xml_text)
    return parse_behaviour_tree_xml(str(path), node_registry=node_factories(spec.catalogue, make_context()))


ROUND_TRIP = [TREES / "demo.yaml", GOOD / "wired.yaml", GOOD / "ticks.yaml"]


@pytest.mark.parametrize("path", ROUND_TRIP, ids=[p.name for p in ROUND_TRIP])
def test_yaml_to_xml_parsed_by_py_trees_is_the_same_tree(path: Path, tmp_path: Path) -> None:
    spec = load_tree(path)
    ours = describe(build_tree(spec, make_context()))
    theirs = describe(_parse_with_py_trees(to_xml(spec, "py_trees"), tmp_path, spec))
    assert ours == theirs


EXPORTS = [(p, d) for p in ROUND_TRIP for d in ("btcpp", "py_trees")] + [(GOOD / "guarded.yaml", "py_trees")]


@pytest.mark.parametrize(("path", "dialect"), EXPORTS, ids=[f"{p.name}-{d}" for p, d in EXPORTS])
def test_xml_and_yaml_exports_load_back_to_the_same_tree(path: Path, dialect: str, tmp_path: Path) -> None:
    spec = load_tree(path)
    expected = describe(build_tree(spec, make_context()))
    (tmp_path / "t.xml").write_text(to_xml(spec, dialect))
    from_xml = load_tree(tmp_path / "t.xml")
    assert describe(build_tree(from_xml, make_context())) == expected
    (tmp_path / "t.yaml").write_text(to_yaml(from_xml))
    assert describe(build_tree(load_tree(tmp_path / "t.yaml"), make_context())) == expected


def test_shipped_mission_trees_round_trip_through_py_trees_parser(tmp_path: Path) -> None:
    compared = 0
    for path in sorted(TREES.glob("*.yaml")):
        spec = load_tree(path)
        if any(p.spec.type == "eternal_guard" for p in spec.plan.walk()):
            continue  # a vinum extension py_trees' parser cannot read
        assert describe(build_tree(spec, make_context())) == describe(_parse_with_py_trees(to_xml(spec, "py_trees"), tmp_path, spec))
        compared += 1
    assert compared >= 2  # the demo and at least one mission


SHIPPED = sorted(TREES.glob("*.yaml"))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_vinum_convert_yaml_to_xml_to_yaml_gives_the_same_tree_for_every_shipped_tree(path: Path, tmp_path: Path, capsys) -> None:
    from vinum_bt.cli import main

    expected = describe(build_tree(load_tree(path), make_context()))
    xml, back, direct = tmp_path / "t.xml", tmp_path / "back.yaml", tmp_path / "direct.yaml"
    assert main(["convert", str(path), str(xml)]) == 0  # choice ports (RowMethod, the row side) are enums
    assert main(["convert", str(xml), str(back)]) == 0
    assert main(["convert", str(path), str(direct)]) == 0
    assert "Traceback" not in capsys.readouterr().err
    for written in (xml, back, direct):
        assert describe(build_tree(load_tree(written), make_context())) == expected, written.name
