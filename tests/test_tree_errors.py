"""The error corpus: every bad tree file gives a positioned message (and the CLI exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest

from vinum_bt.cli import main
from vinum_bt.errors import VinumError
from vinum_bt.tree import load_tree
from vinum_bt.tree.registry import catalogue
from vinum_bt.tree.schema import tree_schema
from vinum_bt.yamlpos import load_yaml

BAD = Path(__file__).parent / "fixtures" / "tree" / "bad"

# (fixture, file the error is in, expected words of the message, line, col)
CORPUS = [
    ("syntax.yaml", "syntax.yaml", "YAML syntax error", 4, 1),
    ("empty.yaml", "empty.yaml", "the tree file is empty", 1, 1),
    ("root_list.yaml", "root_list.yaml", "a tree file must be a mapping", 1, 1),
    ("unknown_type.yaml", "unknown_type.yaml", "unknown node type 'Sucseed' (hint: did you mean 'Succeed'?)", 4, 9),
    ("unknown_port.yaml", "unknown_port.yaml", "unknown port 'duraton' of Wait (hint: did you mean 'duration'?)", 3, 28),
    ("missing_port.yaml", "missing_port.yaml", "missing required port 'duration' of Wait", 4, 9),
    ("wrong_type.yaml", "wrong_type.yaml", "port 'duration' of Wait takes float, not 'soon'", 4, 17),
    ("malformed_key.yaml", "malformed_key.yaml", "malformed blackboard reference '{state'", 3, 20),
    ("unknown_subtree.yaml", "unknown_subtree.yaml", "unknown subtree 'pause_then_chek' (hint: did you mean 'pause_then_check'?)", 7, 9),
    ("missing_import.yaml", "missing_import.yaml", "import not found", 2, 5),
    ("import_cycle_a.yaml", "import_cycle_b.yaml", "import cycle: import_cycle_a.yaml -> import_cycle_b.yaml -> import_cycle_a.yaml", 2, 5),
    ("recursive_subtree.yaml", "recursive_subtree.yaml", "recursive subtree 'outer': outer -> inner -> outer", 10, 7),
    ("unknown_decorator_param.yaml", "unknown_decorator_param.yaml", "unknown parameter 'num_failure' of decorator 'retry' (hint: did you mean 'num_failures'?)", 3, 5),
    ("undefined_param.yaml", "undefined_param.yaml", "undefined param '${wiat}' (hint: did you mean 'wait'?)", 5, 23),
    ("duplicate_names.yaml", "duplicate_names.yaml", "duplicate node name 'Root.Same'", 6, 9),
    ("unwritten_key.yaml", "unwritten_key.yaml", "port 'value' of SetValue reads {never_written} (blackboard key '/never_written') but no node writes it", 6, 47),
    ("laughs.yaml", "laughs.yaml", "YAML error: aliases expand to more than 100000 values", 8, 4),
]


def _diagnostics(name: str) -> list:
    with pytest.raises(VinumError) as caught:
        load_tree(BAD / name)
    return caught.value.diagnostics


@pytest.mark.parametrize(("fixture", "in_file", "words", "line", "col"), CORPUS, ids=[c[0] for c in CORPUS])
def test_error_has_message_and_position(fixture: str, in_file: str, words: str, line: int, col: int) -> None:
    formatted = [d.format() for d in _diagnostics(fixture)]
    expected_prefix = f"{BAD / in_file}:{line}:{col}: error: "
    assert any(f.startswith(expected_prefix) and words in f for f in formatted), formatted


def test_a_check_of_an_unwritten_key_is_only_a_warning(tmp_path: Path) -> None:
    (tmp_path / "t.yaml").write_text("tree:\n  CheckValue: {name: Read, ports: {value: '{never_written}', expected: 1}}\n")
    spec = load_tree(tmp_path / "t.yaml")  # CheckValue fails while its value is unset: a tree may rely on that
    assert [(w.where.line, w.where.col, w.severity) for w in spec.warnings] == [(2, 43, "warning")]
    assert "reads {never_written}" in spec.warnings[0].message and "no node writes it" in spec.warnings[0].message


def test_a_key_written_inside_an_imported_subtree_is_not_unwritten(tmp_path: Path) -> None:
    (tmp_path / "parts.yaml").write_text("subtrees:\n  raise:\n    tree: {SetValue: {name: Raise, ports: {value: 1, output: '{shared}'}}}\n")
    (tmp_path / "main.yaml").write_text(
        "imports: [parts.yaml]\ntree:\n  sequence:\n    name: Root\n    children:\n"
        "      - subtree: {id: raise, name: Up, ports: {shared: '{shared}'}}\n"
        "      - CheckValue: {name: Read, ports: {value: '{shared}', expected: 1}}\n"
    )
    assert load_tree(tmp_path / "main.yaml").warnings == []


def test_all_errors_of_a_file_are_reported_at_once() -> None:
    lines = sorted((d.where.line, d.message.split(" (")[0]) for d in _diagnostics("many_errors.yaml"))
    assert [line for line, _ in lines] == [4, 5, 6, 6, 7]
    assert "takes float, not 'soon'" in lines[0][1]
    assert "unknown node type 'Sucseed'" in lines[1][1]
    assert any("malformed blackboard reference '{a}}'" in m for _, m in lines)


@pytest.mark.parametrize("fixture", [c[0] for c in CORPUS])
def test_cli_prints_positioned_errors_and_exits_2(fixture: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", str(BAD / fixture)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert all(line.split(":")[1].isdigit() for line in err.strip().splitlines()), err


def test_cli_validate_prints_warnings_and_ok(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "parts.yaml").write_text("tree: Succeed\n")
    (tmp_path / "main.yaml").write_text("imports: [parts.yaml]\ntree: Succeed\n")
    assert main(["validate", str(tmp_path / "main.yaml")]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("OK ") and "1 warning" in out
    assert f"{tmp_path / 'parts.yaml'}:1:1: warning: the `tree:` of imported file parts.yaml is ignored" in err


def test_bad_set_item_and_unknown_param_are_user_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "demo", "--set", "novalue"]) == 2
    assert "bad --set item 'novalue'" in capsys.readouterr().err
    assert main(["validate", "demo", "--set", "wiat=1"]) == 2
    err = capsys.readouterr().err
    assert "unknown param 'wiat'" in err and "did you mean 'wait'" in err


# The schema catches what is local to one node; the rest needs `vinum validate`.
SCHEMA_DETECTABLE = [
    "empty.yaml",
    "root_list.yaml",
    "unknown_type.yaml",
    "unknown_port.yaml",
    "missing_port.yaml",
    "wrong_type.yaml",
    "unknown_decorator_param.yaml",
    "many_errors.yaml",
]


@pytest.fixture(scope="module")
def validator() -> jsonschema.Draft202012Validator:
    schema = tree_schema(catalogue())
    jsonschema.Draft202012Validator.check_schema(schema)
    json.dumps(schema)  # it must be plain JSON
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("fixture", SCHEMA_DETECTABLE)
def test_schema_rejects_bad_fixtures(validator: jsonschema.Draft202012Validator, fixture: str) -> None:
    assert not validator.is_valid(load_yaml(BAD / fixture))


def test_schema_accepts_shipped_trees(validator: jsonschema.Draft202012Validator) -> None:
    trees = Path(__file__).parent.parent / "trees"
    files = sorted(trees.glob("*.yaml")) + sorted((trees / "subtrees").glob("*.yaml"))
    assert files
    for path in files:
        errors = [e.message for e in validator.iter_errors(load_yaml(path))]
        assert not errors, (path, errors[:3])


def test_an_xml_billion_laughs_is_refused_at_its_entity_declarations(tmp_path: Path) -> None:
    entities = ['<!ENTITY lol0 "lol">'] + [f'<!ENTITY lol{i} "{f"&lol{i - 1};" * 10}">' for i in range(1, 10)]
    path = tmp_path / "laughs.xml"
    path.write_text(
        '<?xml version="1.0"?>\n<!DOCTYPE root [\n' + "\n".join(entities) + ']>\n<root BTCPP_format="4" main_tree_to_execute="M">'
        '<BehaviorTree ID="M"><SetValue name="A" value="&lol9;" output="{x}"/></BehaviorTree></root>\n'
    )
    with pytest.raises(VinumError) as caught:
        load_tree(path)
    assert [d.format() for d in caught.value.diagnostics] == [f"{path}:3:0: error: XML entity declarations are not allowed"]


@pytest.mark.parametrize(
    ("text", "where", "words"),
    [
        ("a: &a [1, *a]\n", "1:4", "a recursive alias"),
        ("a: " + "[" * 201 + "]" * 201 + "\n", "1:202", "nested more than 200 deep"),
        ("a: &a 1\nb: [" + ", ".join(["*a"] * 1001) + "]\n", "2:4", "more than 1000 aliases"),
    ],
    ids=["recursive", "deep", "many"],
)
def test_yaml_aliases_and_nesting_are_bounded_in_every_file(text: str, where: str, words: str) -> None:
    from vinum_bt.yamlpos import load_yaml_text

    with pytest.raises(VinumError) as caught:
        load_yaml_text(text, "x.yaml")
    assert caught.value.diagnostics[0].format().startswith(f"x.yaml:{where}: error: YAML error: {words}")


def test_plain_aliases_and_merge_keys_still_load() -> None:
    from vinum_bt.yamlpos import load_yaml_text

    data = load_yaml_text("base: &b {speed: 0.4, turn: 0.6}\nfast:\n  <<: *b\n  speed: 0.8\nsame: [*b, *b]\n", "x.yaml")
    assert data["fast"] == {"speed": 0.8, "turn": 0.6} and data["same"] == [data["base"], data["base"]]
