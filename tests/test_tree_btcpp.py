"""BT.CPP v4 for real: exported trees load and tick in BehaviorTree.CPP itself, and BT.CPP trees mean in vinum what they mean there.

BT.CPP is the real parser and executor from the ``behaviortreepy`` bindings (see
``btcpp_harness``): every leaf is a stub that reads and writes the blackboard, so
the blackboard entry BT.CPP resolved for each leaf port is compared with the key
vinum's plan gives it, and both runners tick the same stub schedules to the same
sequence of leaf ticks.
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from btcpp_harness import (
    BUILTIN,
    btcpp_entries,
    btcpp_runs,
    catalogue_model,
    same_text,
    schedules,
    vinum_leaves,
    vinum_ports,
    vinum_trace,
    xml_model,
)

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.tree import load_tree, to_xml, to_yaml
from vinum_bt.tree.spec import TreeSpec

TREES = sorted((Path(__file__).parent.parent / "trees").glob("*.yaml"))
BTCPP = Path(__file__).parent / "fixtures" / "tree" / "btcpp"
GOOD = Path(__file__).parent / "fixtures" / "tree" / "good"


def _leaf_types(spec: TreeSpec) -> set[str]:
    return {p.spec.type for p in spec.plan.walk() if p.spec.kind == "leaf"} - set(BUILTIN)


def assert_btcpp_wiring_is_vinums(spec: TreeSpec, runs, every_port: bool = True) -> int:
    """Every leaf port BT.CPP ticked resolves as in vinum's plan (and, with ``every_port``, every port of
    every leaf as written was ticked in at least one place); returns how many accesses were compared."""
    entries, initial = btcpp_entries(runs)
    ours = vinum_ports(spec)
    entry_of_key: dict[str, tuple[str, str]] = {}
    key_of_entry: dict[tuple[str, str], str] = {}
    compared = 0
    for access, (kind, value) in sorted(ours.items()):
        if access not in entries:
            continue  # that leaf was not ticked by any schedule
        compared += 1
        if kind != "key":  # a literal or a port default: BT.CPP must hold the same text
            assert same_text(initial.get(access, ""), value), (access, kind, value, initial.get(access))
            continue
        entry = entries[access]
        assert entry_of_key.setdefault(value, entry) == entry, f"vinum's key {value} is two BT.CPP entries ({access})"
        assert key_of_entry.setdefault(entry, value) == value, f"BT.CPP shares {access} with {key_of_entry[entry]}"
    leaves = vinum_leaves(spec)
    if not every_port:
        return compared
    as_written = {(id(leaves[leaf].spec), port) for leaf, port in ours}
    checked = {(id(leaves[leaf].spec), port) for leaf, port in ours if (leaf, port) in entries}
    assert checked == as_written, "some port of a leaf as written in the file was never exercised by BT.CPP"
    return compared


@pytest.mark.slow
@pytest.mark.parametrize("path", TREES, ids=[p.stem for p in TREES])
def test_shipped_tree_exported_loads_and_ticks_in_btcpp_with_vinums_keys(path: Path) -> None:
    spec = load_tree(path)
    xml_text = to_xml(spec)
    for tree in ET.fromstring(xml_text).iter("BehaviorTree"):
        assert set(tree.attrib) == {"ID"}  # BT.CPP ignores anything else there: defaults go to TreeNodesModel
    model = xml_model(xml_text)
    assert model == catalogue_model(spec.catalogue, _leaf_types(spec))  # every leaf's ports and defaults declared
    plans = schedules(sorted(vinum_leaves(spec)))
    runs = btcpp_runs(xml_text, model, plans)
    assert_btcpp_wiring_is_vinums(spec, runs)
    for run in runs[:: max(1, len(runs) // 25)]:
        assert run.trace == vinum_trace(spec, run.schedule), run.schedule


def test_btcpp_authored_tree_runs_in_vinum_with_btcpp_meaning() -> None:
    spec = load_tree(BTCPP / "native.xml")
    leaves = vinum_leaves(spec)
    # _autoremap: the leaf reads its parent's {goal}; a plain instance has its own, and TreeNodesModel defaults
    assert leaves["Shared/HasGoal"].remappings["value"] == "/goal"
    assert leaves["Own/HasGoal"].remappings["value"] == "/Own/goal"
    assert leaves["Own/Arrive"].remappings["value"] == "/goal"  # target defaults to {goal} in the model
    assert leaves["Shared/Arrive"].remappings["value"] == "/target"  # BT.CPP applies no default with _autoremap
    reach = {p.name: p.kwargs for p in spec.plan.walk() if p.spec.type == "retry"}
    assert reach["Native.Steps.Shared.Reach"] == {"num_failures": 3} and reach["Native.Steps.Own.Reach"] == {"num_failures": 2}
    xml_text = (BTCPP / "native.xml").read_text()
    runs = btcpp_runs(xml_text, catalogue_model(spec.catalogue, _leaf_types(spec)), schedules(sorted(leaves)))
    assert assert_btcpp_wiring_is_vinums(spec, runs) == len(vinum_ports(spec))
    for run in runs:
        assert run.trace == vinum_trace(spec, run.schedule), run.schedule
    assert len({tuple(run.trace) for run in runs}) > 10  # the schedules really drive different paths


def test_btcpp_parallel_thresholds_map_to_py_trees_policies() -> None:
    spec = load_tree(BTCPP / "parallel.xml")
    policies = {p.name: p.kwargs["policy"] for p in spec.plan.walk() if p.spec.type == "parallel"}
    assert policies == {"Both.All": "success_on_all", "Both.One": "success_on_one"}
    runs = btcpp_runs((BTCPP / "parallel.xml").read_text(), catalogue_model(spec.catalogue, _leaf_types(spec)), schedules(sorted(vinum_leaves(spec))))
    # BT.CPP stops at the first child that meets a threshold, so with instant leaves it never ticks "Idle"
    assert assert_btcpp_wiring_is_vinums(spec, runs, every_port=False) == len(vinum_ports(spec)) - 1


def _signature(spec: TreeSpec) -> list[tuple]:
    return [(p.spec.kind, p.cls.__name__, p.name, sorted(p.kwargs.items(), key=str), sorted(p.remappings.items())) for p in spec.plan.walk()]


@pytest.mark.parametrize("path", [*TREES, GOOD / "wired.yaml", GOOD / "ticks.yaml"], ids=lambda p: p.stem)
def test_yaml_to_btcpp_xml_to_yaml_is_the_same_tree(path: Path, tmp_path: Path) -> None:
    spec = load_tree(path)
    (tmp_path / "t.xml").write_text(to_xml(spec))
    from_xml = load_tree(tmp_path / "t.xml")
    (tmp_path / "t.yaml").write_text(to_yaml(from_xml))
    back = load_tree(tmp_path / "t.yaml")
    assert to_yaml(back) == to_yaml(dataclasses.replace(spec, description="", defaults={}))  # BT.CPP XML has no place for a description or the default world
    if all(p.spec.name for p in spec.plan.walk()):  # unnamed nodes get fresh uuid names on every load
        assert _signature(back) == _signature(spec) == _signature(from_xml)


def test_btcpp_xml_to_yaml_to_btcpp_xml_still_loads_in_btcpp(tmp_path: Path) -> None:
    native = load_tree(BTCPP / "native.xml")
    (tmp_path / "native.yaml").write_text(to_yaml(native))
    spec = load_tree(tmp_path / "native.yaml")
    xml_text = to_xml(spec)
    for tag in ("SequenceWithMemory", "ReactiveSequence", "ReactiveFallback", "KeepRunningUntilFailure", "Delay"):
        assert f"<{tag} " in xml_text
    assert '_autoremap="true"' in xml_text
    assert to_xml(native) == xml_text  # and straight from the hand-written XML (vinum convert a.xml b.xml)
    runs = btcpp_runs(xml_text, xml_model(xml_text), schedules(sorted(vinum_leaves(spec))))
    assert assert_btcpp_wiring_is_vinums(spec, runs) == len(vinum_ports(spec))
    assert [r.trace for r in runs] == [vinum_trace(native, r.schedule) for r in runs]


def _errors(exc: pytest.ExceptionInfo[VinumError]) -> list[str]:
    return [d.format() for d in exc.value.diagnostics]


def test_btcpp_scripts_and_conditions_are_positioned_errors() -> None:
    with pytest.raises(VinumError) as exc:
        load_tree(BTCPP / "script.xml")
    lines = _errors(exc)
    assert len(lines) == 3
    assert lines[0].startswith(f"{BTCPP / 'script.xml'}:5:7: error: BT.CPP's <Script> has no faithful vinum form")
    assert ":6:7: error: <SetValue> has the pre/post condition _skipIf" in lines[1]
    assert ":7:7: error: <SubTree> attribute _while" in lines[2]


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('<Parallel success_count="2"><AlwaysSuccess/><AlwaysSuccess/><AlwaysSuccess/></Parallel>', 'success_count="2"> has no py_trees form'),
        ('<RetryUntilSuccessful num_attempts="-1"><AlwaysSuccess/></RetryUntilSuccessful>', 'num_attempts="-1"> has no py_trees form'),
        ("<RunOnce><AlwaysSuccess/></RunOnce>", "returns SKIPPED"),
        ('<Timeout msec="{t}"><AlwaysSuccess/></Timeout>', "msec of <Timeout> is wired to {t}"),
        ('<Sequence memory="true"><ReactiveSequence><AlwaysSuccess/></ReactiveSequence></Sequence>', "mixes the two XML dialects"),
        ('<Fallback foo="1"><AlwaysSuccess/></Fallback>', "unknown attribute 'foo' of BT.CPP's <Fallback>"),
        ("<IfThenElse><AlwaysSuccess/><AlwaysSuccess/></IfThenElse>", "no faithful vinum form"),
    ],
)
def test_btcpp_nodes_without_a_faithful_mapping_are_refused(body: str, message: str, tmp_path: Path) -> None:
    path = tmp_path / "t.xml"
    path.write_text(f'<root BTCPP_format="4" main_tree_to_execute="T">\n  <BehaviorTree ID="T">\n    {body}\n  </BehaviorTree>\n</root>\n')
    with pytest.raises(VinumError) as exc:
        load_tree(path)
    assert any(message in line and f"{path}:3:" in line for line in _errors(exc)), _errors(exc)


@pytest.mark.parametrize(
    ("node", "message"),
    [
        ("eternal_guard: {condition: {key: paused, op: exists}, child: Succeed}", "decorator 'eternal_guard' has no BT.CPP v4 node"),
        ("running_is_failure: {child: Succeed}", "decorator 'running_is_failure' has no BT.CPP v4 node"),
        ("parallel: {policy: success_on_all, synchronise: false, children: [Succeed]}", "synchronise: false"),
        ("timeout: {duration: 0.0005, child: Succeed}", "not a whole number of milliseconds"),
    ],
)
def test_vinum_nodes_without_a_btcpp_node_are_export_errors(node: str, message: str, tmp_path: Path) -> None:
    path = tmp_path / "t.yaml"
    path.write_text(f"tree:\n  sequence:\n    children:\n      - {node}\n")
    spec = load_tree(path)
    with pytest.raises(VinumError) as exc:
        to_xml(spec)
    assert any(message in line and f"{path}:4:" in line for line in _errors(exc)), _errors(exc)
    if "eternal_guard" in node or "synchronise" in node:
        assert "<EternalGuard" in to_xml(spec, "py_trees") or 'synchronise="false"' in to_xml(spec, "py_trees")


def test_convert_dialects_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["convert", "demo", str(tmp_path / "bt.xml")]) == 0
    assert main(["convert", "demo", str(tmp_path / "py.xml"), "--dialect", "py_trees"]) == 0
    assert "btcpp dialect" in capsys.readouterr().out
    assert "<RetryUntilSuccessful" in (tmp_path / "bt.xml").read_text()
    assert '<Retry name="Patient" num_failures="2">' in (tmp_path / "py.xml").read_text()
    assert to_yaml(load_tree(tmp_path / "bt.xml")) == to_yaml(load_tree(tmp_path / "py.xml"))
    (tmp_path / "auto.xml").write_text((BTCPP / "native.xml").read_text())
    assert main(["convert", str(tmp_path / "auto.xml"), str(tmp_path / "x.xml"), "--dialect", "py_trees"]) == 2
    assert "has no py_trees XML form" in capsys.readouterr().err
    assert main(["convert", "demo", str(tmp_path / "d.yaml"), "--dialect", "btcpp"]) == 2
