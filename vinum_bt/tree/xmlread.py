"""Read a BT.CPP v4 XML tree file into the same positioned data a YAML tree file gives.

The XML is parsed with expat (no entity expansion, no external resources) into
:class:`~vinum_bt.yamlpos.PosDict` / :class:`~vinum_bt.yamlpos.PosList` data shaped like a
YAML tree file, with each element's ``line:col``, so one validator checks both formats
and every error names its place. The mapping is the one py_trees' XML parser applies:

* ``<root main_tree_to_execute="Main">``: ``<BehaviorTree ID="Main">`` is ``tree:``,
  every other ``<BehaviorTree ID="x" port="...">`` is the subtree template ``x`` (its
  attributes are the template's default ports);
* ``<Import src=...>`` / ``<Include file=...>`` (or BT.CPP's ``path=``) are ``imports:``;
* ``<Sequence>``, ``<Fallback>``, ``<Parallel>``, every py_trees decorator tag, and
  ``<SubTree ID=... name=...>`` map to their YAML node types; any other tag is a leaf
  whose attributes (except ``name``) are its ports;
* ``<EternalGuard key= op= value=>`` (vinum's form of eternal_guard) reads ``value``
  as a YAML scalar, so ``value="false"`` is the boolean;
* ``<TreeNodesModel>`` (Groot2's node declarations) is ignored.
"""

from __future__ import annotations

from typing import Any
from xml.parsers import expat

from vinum_bt.errors import Diagnostic, Position, VinumError
from vinum_bt.tree.kinds import COMPOSITES, DECORATORS_BY_TAG
from vinum_bt.tree.params import yaml_scalar
from vinum_bt.yamlpos import PosDict, PosList

__all__ = ["read_xml_tree"]


class _Element:
    __slots__ = ("tag", "attrib", "children", "pos")

    def __init__(self, tag: str, attrib: dict[str, str], pos: Position) -> None:
        self.tag, self.attrib, self.children, self.pos = tag, attrib, [], pos


def _parse(text: str, path: str) -> _Element:
    parser = expat.ParserCreate()
    stack: list[_Element] = []
    roots: list[_Element] = []

    def start(tag: str, attrib: dict[str, str]) -> None:
        element = _Element(tag, attrib, Position(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1))
        (stack[-1].children if stack else roots).append(element)
        stack.append(element)

    def refuse_entities(*_: Any) -> None:
        raise VinumError([Diagnostic(Position(path, parser.CurrentLineNumber), "XML entity declarations are not allowed")])

    parser.StartElementHandler = start
    parser.EndElementHandler = lambda tag: stack.pop()
    parser.EntityDeclHandler = refuse_entities
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        where = Position(path, exc.lineno, exc.offset + 1)
        raise VinumError([Diagnostic(where, f"XML syntax error: {expat.errors.messages[exc.code]}")]) from None
    return roots[0]


def _mapping(pos: Position, items: list[tuple[str, Any, Position]]) -> PosDict:
    result = PosDict()
    result.pos, result.key_pos, result.value_pos = pos, {}, {}
    for key, value, where in items:
        result[key] = value
        result.key_pos[key] = where
        result.value_pos[key] = where
    return result


def _sequence(pos: Position, items: list[Any]) -> PosList:
    result = PosList(items)
    result.pos = pos
    result.item_pos = [getattr(item, "pos", pos) for item in items]
    return result


def _attrs(element: _Element, skip: tuple[str, ...] = ()) -> list[tuple[str, Any, Position]]:
    return [(k, v, element.pos) for k, v in element.attrib.items() if k not in skip]


def _node(element: _Element) -> PosDict:
    tag = element.tag
    lowered = tag.lower()
    children = [_node(child) for child in element.children]
    fields = _attrs(element)
    if lowered in COMPOSITES:
        node_type = lowered
        fields.append(("children", _sequence(element.pos, children), element.pos))
    elif lowered in DECORATORS_BY_TAG:
        node_type = DECORATORS_BY_TAG[lowered].name
        if lowered == "eternalguard":
            condition = [
                (k, yaml_scalar(v, str(element.pos)) if k == "value" else v, element.pos)
                for k, v, _ in fields
                if k in ("key", "op", "value")
            ]
            fields = [f for f in fields if f[0] not in ("key", "op", "value")]
            fields.append(("condition", _mapping(element.pos, condition), element.pos))
        if len(children) == 1:
            fields.append(("child", children[0], element.pos))
        elif children:
            fields.append(("children", _sequence(element.pos, children), element.pos))
    elif lowered in ("subtree", "subtreeplus"):
        node_type = "subtree"
        fields = _attrs(element, ("ID", "name"))
        head = [("id", element.attrib.get("ID", ""), element.pos)]
        if "name" in element.attrib:
            head.append(("name", element.attrib["name"], element.pos))
        fields = head + ([("ports", _mapping(element.pos, fields), element.pos)] if fields else [])
    else:
        node_type = tag
        ports = _attrs(element, ("name",))
        fields = [("name", element.attrib["name"], element.pos)] if "name" in element.attrib else []
        if ports:
            fields.append(("ports", _mapping(element.pos, ports), element.pos))
        if children:
            fields.append(("children", _sequence(element.pos, children), element.pos))
    return _mapping(element.pos, [(node_type, _mapping(element.pos, fields), element.pos)])


def _tree_root(bt: _Element, path: str) -> PosDict | None:
    if len(bt.children) != 1:
        raise VinumError(
            [Diagnostic(bt.pos, f"<BehaviorTree ID='{bt.attrib.get('ID', '')}'> must have exactly one child node")]
        )
    return _node(bt.children[0])


def read_xml_tree(text: str, path: str) -> PosDict:
    """Parse BT.CPP v4 XML ``text`` into YAML-shaped positioned data."""
    root = _parse(text, path)
    if root.tag != "root":
        raise VinumError([Diagnostic(root.pos, f"the XML root element must be <root>, not <{root.tag}>")])
    trees = [e for e in root.children if e.tag == "BehaviorTree"]
    problems = [Diagnostic(e.pos, "<BehaviorTree> needs an ID attribute") for e in trees if "ID" not in e.attrib]
    if problems:
        raise VinumError(problems)
    main_id = root.attrib.get("main_tree_to_execute") or (trees[0].attrib["ID"] if len(trees) == 1 else "")
    items: list[tuple[str, Any, Position]] = [("name", main_id, root.pos)] if main_id else []
    imports = [
        e.attrib.get("src") or e.attrib.get("file") or e.attrib.get("path") or ""
        for e in root.children
        if e.tag.lower() in ("import", "include")
    ]
    if imports:
        items.append(("imports", _sequence(root.pos, imports), root.pos))
    templates = []
    for bt in trees:
        if bt.attrib["ID"] == main_id:
            items.append(("tree", _tree_root(bt, path), bt.pos))
            continue
        fields = [("tree", _tree_root(bt, path), bt.pos)]
        ports = _attrs(bt, ("ID",))
        if ports:
            fields.insert(0, ("ports", _mapping(bt.pos, ports), bt.pos))
        templates.append((bt.attrib["ID"], _mapping(bt.pos, fields), bt.pos))
    if templates:
        items.append(("subtrees", _mapping(root.pos, templates), root.pos))
    if main_id and not any(k == "tree" for k, _, _ in items) and trees:
        raise VinumError([Diagnostic(root.pos, f"main_tree_to_execute '{main_id}' names no <BehaviorTree>")])
    return _mapping(root.pos, items)
