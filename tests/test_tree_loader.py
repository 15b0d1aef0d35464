"""Loading tree files: params, subtree namespaces and keys, literal types, XML, the catalogue."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import py_trees
import pytest
from test_tree_support import make_context

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.tree import build_tree, load_tree, parse_set
from vinum_bt.tree.registry import catalogue

GOOD = Path(__file__).parent / "fixtures" / "tree" / "good"


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def _plan(spec) -> dict[str, object]:
    return {p.name: p for p in spec.plan.walk()}


def test_params_file_defaults_then_config_then_set(tmp_path: Path) -> None:
    config = _write(tmp_path, "c.yaml", "params: {wait: 2.0, target: go}\n")
    assert load_tree("demo").params == {"wait": 0.5, "target": "ready"}
    assert load_tree("demo", config=config).params == {"wait": 2.0, "target": "go"}
    spec = load_tree("demo", config=config, params={"wait": 4})
    assert spec.params == {"wait": 4, "target": "go"}
    pause = _plan(spec)["Demo.FirstStop.PauseThenCheck.Pause"]
    assert pause.remappings["duration"].endswith("__const_4")  # ${wait} keeps the param's own value


def test_parse_set_reads_yaml_scalars() -> None:
    assert parse_set(["a=3", "b=2.5", "c=true", "d=hello", "e="]) == {"a": 3, "b": 2.5, "c": True, "d": "hello", "e": ""}
    for bad in (["novalue"], ["=3"], ["a b=1"]):
        with pytest.raises(VinumError, match="bad --set item"):
            parse_set(bad)


def test_subtree_instances_get_their_own_namespace_and_remappings() -> None:
    spec = load_tree(GOOD / "wired.yaml")
    plan = _plan(spec)
    assert plan["Root.Raise"].remappings["output"] == "/flag"
    assert plan["Root.A.Tries.Check"].remappings["value"] == "/flag"  # through the instance port
    assert plan["Root.B.Tries.Check"].remappings["value"] == "/other"
    assert plan["Root.A.Tries"].namespace == "/A" and plan["Root.B.Tries"].namespace == "/B"
    assert plan["Root.A.Tries"].kwargs == {"num_failures": 3}  # wired to the instance's literal
    assert plan["Root.B.Tries"].kwargs == {"num_failures": 2}  # the template's default
    assert spec.warnings == []
    assert [e.name for e in plan["Root.A.Tries"].entered] == ["A"]


def test_built_tree_has_injected_context_and_typed_literals() -> None:
    context = make_context()
    root = build_tree(load_tree("demo"), context)
    nodes = {n.name: n for n in root.iterate()}
    pause = nodes["Demo.FirstStop.PauseThenCheck.Pause"]
    assert pause.context is context
    assert pause.get_input("duration") == 0.5 and isinstance(pause.get_input("duration"), float)
    assert isinstance(nodes["Demo.Patient"], py_trees.decorators.Retry)
    assert nodes["Demo.Patient"].num_failures == 2


def test_demo_runs_to_success_on_the_mission_clock() -> None:
    context = make_context()
    root = build_tree(load_tree("demo"), context)
    for _ in range(100):
        root.tick_once()
        if root.status != py_trees.common.Status.RUNNING:
            break
        context.adapter.clock.t += 0.1
    assert root.status == py_trees.common.Status.SUCCESS
    assert context.adapter.clock.t >= 0.5 + 1.0 + 0.2 - 1e-9  # every Wait waited its mission time


@pytest.mark.parametrize(("paused", "expected"), [(False, "SUCCESS"), (True, "FAILURE")])
def test_eternal_guard_compares_a_blackboard_value(tmp_path: Path, paused: bool, expected: str) -> None:
    text = (GOOD / "guarded.yaml").read_text().replace("value: false, output", f"value: {str(paused).lower()}, output")
    context = make_context()
    root = build_tree(load_tree(_write(tmp_path, "g.yaml", text)), context)
    for _ in range(10):
        root.tick_once()
        context.adapter.clock.t += 0.1
        if root.status != py_trees.common.Status.RUNNING:
            break
    assert root.status.name == expected


def test_literals_are_checked_against_port_types(tmp_path: Path) -> None:
    ok = _write(tmp_path, "ok.yaml", "tree: {Wait: {ports: {duration: 2}}}\n")  # an int is a fine float
    assert load_tree(ok)
    for value, words in (("true", "takes float, not 'true'"), ("[1, 2]", "takes float, not '1,2'"), ("null", "cannot be null")):
        bad = _write(tmp_path, "bad.yaml", f"tree: {{Wait: {{ports: {{duration: {value}}}}}}}\n")
        with pytest.raises(VinumError, match=words.replace("[", r"\[")):
            load_tree(bad)


def test_literal_through_a_subtree_port_is_checked_where_it_is_written(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        "t.yaml",
        """\
        subtrees:
          pause:
            tree: {Wait: {name: P, ports: {duration: "{seconds}"}}}
        tree:
          subtree: {id: pause, name: S, ports: {seconds: soon}}
        """,
    )
    with pytest.raises(VinumError) as caught:
        load_tree(path)
    (diagnostic,) = caught.value.diagnostics
    assert (diagnostic.where.line, diagnostic.where.col) == (5, 50)
    assert "takes float, not 'soon'" in diagnostic.message


def test_xml_tree_loads_with_positions(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        "t.xml",
        """\
        <root BTCPP_format="4" main_tree_to_execute="Main">
          <BehaviorTree ID="Main">
            <Sequence name="Root">
              <Wait name="W" duration="0.5"/>
              <Waitt name="X"/>
            </Sequence>
          </BehaviorTree>
        </root>
        """,
    )
    with pytest.raises(VinumError) as caught:
        load_tree(path)
    (diagnostic,) = caught.value.diagnostics
    assert (diagnostic.where.line, diagnostic.where.col) == (5, 7) and "unknown node type 'Waitt'" in diagnostic.message
    path.write_text(path.read_text().replace('<Waitt name="X"/>', ""))
    assert [p.name for p in load_tree(path).plan.walk()] == ["Root", "Root.W"]
    path.write_text("<root><BehaviorTree ID='x'>")
    with pytest.raises(VinumError, match="XML syntax error"):
        load_tree(path)


def test_catalogue_has_shipped_leaves_and_behaviours_dirs(tmp_path: Path) -> None:
    assert {"Succeed", "Fail", "Running", "Wait", "SetValue", "CheckValue"} <= set(catalogue())
    _write(
        tmp_path,
        "mine.py",
        """\
        from py_trees.common import Status
        from py_trees.ports import BehaviourWithPorts, PortInformation

        class Beep(BehaviourWithPorts, register=False):
            '''Say beep.'''
            INPUT_PORTS = {"loud": PortInformation(bool, required=False, default_value=False)}
            OUTPUT_PORTS = {}

            def update(self):
                return Status.SUCCESS
        """,
    )
    assert "Beep" not in catalogue()
    assert "Beep" in catalogue([tmp_path])
    tree = _write(tmp_path, "t.yaml", "tree: {Beep: {ports: {loud: true}}}\n")
    with pytest.raises(VinumError, match="unknown node type 'Beep'"):
        load_tree(tree)
    root = build_tree(load_tree(tree, behaviour_dirs=[tmp_path]), make_context())
    root.tick_once()
    assert root.status == py_trees.common.Status.SUCCESS
    (tmp_path / "broken.py").write_text("raise RuntimeError('boom')\n")
    with pytest.raises(VinumError, match="cannot import behaviours file .*boom"):
        catalogue([tmp_path])


def test_behaviours_command_lists_ports(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["behaviours", "--json"]) == 0
    entries = {e["type"]: e for e in json.loads(capsys.readouterr().out)}
    wait = entries["Wait"]
    assert wait["module"] == "behaviours.common" and wait["summary"].startswith("Stay RUNNING")
    assert wait["inputs"]["duration"] == {"type": "float", "required": True, "default": None, "description": "seconds of mission time to wait"}
    assert main(["behaviours"]) == 0
    assert "Wait  (behaviours.common)" in capsys.readouterr().out


def test_show_convert_and_schema_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["show", "demo", "--dot", str(tmp_path / "t.dot")]) == 0
    out = capsys.readouterr().out
    assert "⤷ subtree pause_then_check as FirstStop (namespace /FirstStop)" in out
    assert "value → /state" in out and "duration = 0.5" in out
    assert (tmp_path / "t.dot").read_text().startswith('digraph "demo"')
    assert main(["convert", "demo", str(tmp_path / "t.xml")]) == 0
    assert main(["convert", str(tmp_path / "t.xml"), str(tmp_path / "back.yaml")]) == 0
    assert main(["validate", str(tmp_path / "back.yaml")]) == 0
    assert main(["convert", "demo", str(tmp_path / "t.txt")]) == 2
    assert main(["schema", "-o", str(tmp_path / "s.json")]) == 0
    variants = json.loads((tmp_path / "s.json").read_text())["$defs"]["node"]["anyOf"]
    assert any(v.get("properties", {}).get("Wait") for v in variants)


def test_a_port_with_fixed_choices_refuses_a_typo_when_the_tree_loads() -> None:
    # the supervised mode and the row-fit method are chosen in params; a typo must stop the
    # run before the robot walks, not when the first vine is reached
    with pytest.raises(VinumError) as caught:
        load_tree("vineyard_row", params={"autonomy": "supervisd", "row_method": "ransack"})
    messages = [d.format() for d in caught.value.diagnostics]
    assert any(
        "approach_and_prune.yaml:" in m and "port 'autonomy' of AwaitConfirmation takes one of full, supervised, not 'supervisd'" in m and "did you mean 'supervised'" in m
        for m in messages
    )
    assert any("port 'method' of FitRow takes one of determinant, ransac, not 'ransack'" in m for m in messages)
    spec = load_tree("vineyard_row", params={"autonomy": "supervised", "row_method": "determinant"})
    assert spec.params["autonomy"] == "supervised"


def test_the_schema_lists_the_choices_of_such_ports(capsys) -> None:
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    text = json.dumps(schema)
    assert '"enum": ["full", "supervised"]' in text and '"enum": ["determinant", "ransac"]' in text
