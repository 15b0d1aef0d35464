"""Fuzzing the loader: whatever text a tree file holds, load_tree gives a tree or a VinumError."""

from __future__ import annotations

import tempfile
from pathlib import Path

import yaml
from hypothesis import given
from hypothesis import strategies as st

from vinum_bt.errors import VinumError
from vinum_bt.tree import load_tree, to_xml

FIXTURES = Path(__file__).parent / "fixtures" / "tree"
SEEDS = [p.read_text() for p in sorted((FIXTURES / "good").glob("*.yaml"))]
XML_SEED = to_xml(load_tree(FIXTURES / "good" / "wired.yaml"))
WORDS = [
    "tree",
    "subtrees",
    "imports",
    "params",
    "sequence",
    "selector",
    "parallel",
    "retry",
    "eternal_guard",
    "oneshot",
    "subtree",
    "id",
    "ports",
    "children",
    "child",
    "name",
    "memory",
    "policy",
    "num_failures",
    "Wait",
    "SetValue",
    "CheckValue",
    "Succeed",
    "duration",
    "value",
    "output",
    "{x}",
    "${p}",
    "{",
    "}",
    "[",
    "]",
    ":",
    "-",
    "\n",
    "  ",
    "null",
    "true",
    "1.5",
    "success_on_all",
    "condition",
    "op",
    "==",
    "&a",
    "*a",
]
_DIR = Path(tempfile.mkdtemp(prefix="vinum_fuzz_"))


def _load(text: str, suffix: str = ".yaml") -> None:
    path = _DIR / f"fuzz{suffix}"
    path.write_text(text, encoding="utf-8")
    try:
        load_tree(path)
    except VinumError as exc:
        assert exc.diagnostics and all(d.message for d in exc.diagnostics)


@st.composite
def mutated(draw: st.DrawFn, seeds: list[str]) -> str:
    text = draw(st.sampled_from(seeds))
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(text)))
        cut = draw(st.integers(0, 12))
        insert = draw(st.sampled_from(WORDS) | st.text(max_size=4))
        text = text[:at] + insert + text[at + cut :]
    return text


node_data = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 3) | st.floats(allow_nan=False) | st.sampled_from(WORDS),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.sampled_from(WORDS), inner, max_size=3),
    max_leaves=12,
)


@given(mutated(SEEDS))
def test_mutated_yaml_trees_only_raise_vinum_errors(text: str) -> None:
    _load(text)


@given(st.dictionaries(st.sampled_from(WORDS), node_data, max_size=4))
def test_random_yaml_documents_only_raise_vinum_errors(doc: dict) -> None:
    _load(yaml.safe_dump(doc))


@given(st.text(max_size=60))
def test_random_text_only_raises_vinum_errors(text: str) -> None:
    _load(text)


@given(mutated([XML_SEED]))
def test_mutated_xml_trees_only_raise_vinum_errors(text: str) -> None:
    _load(text, ".xml")
