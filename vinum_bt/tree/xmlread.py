"""Read a tree XML file -- BT.CPP v4 or py_trees' dialect -- into the data a YAML tree file gives.

The XML is parsed with expat (no entity expansion, no external resources) into
:class:`~vinum_bt.yamlpos.PosDict` / :class:`~vinum_bt.yamlpos.PosList` data shaped like a
YAML tree file, with each element's ``line:col``, so one validator checks both formats
and every error names its place.

Both dialects share ``<root BTCPP_format="4">``; which one a file is written in is
told by what it uses: py_trees' own tags (``<Selector>``, ``<Retry>``,
``<FailureIsSuccess>`` ...), their parameters (``memory``, ``policy``,
``num_success``, ``num_failures``, ``duration``) or attributes on ``<BehaviorTree>``
make it py_trees'; anything else is BT.CPP's (a file mixing both is an error naming
one of each). Common to both:

* ``<root main_tree_to_execute="Main">``: ``<BehaviorTree ID="Main">`` is ``tree:``,
  every other ``<BehaviorTree ID="x">`` is the subtree template ``x``;
* ``<Import src=...>`` / ``<Include file=...>`` (or BT.CPP's ``path=``) are ``imports:``;
* any tag that is not a node of the dialect is a leaf whose attributes (except
  ``name``) are its ports.

BT.CPP's dialect is read with BT.CPP's meaning through the table of
:mod:`~vinum_bt.tree.btcpp` (``ReactiveSequence`` is a sequence without memory,
``RetryUntilSuccessful num_attempts`` a retry, ``Timeout msec`` a timeout in
seconds ...; ``<Action ID=..>``-style nodes too); a template's default ports are the
``default`` values of its ``<TreeNodesModel><SubTree>`` ports; a ``SubTree``'s
``_autoremap`` is the subtree's ``autoremap``. A node or attribute without a
faithful vinum form -- ``Script``, pre/post conditions (``_skipIf``, ``_while`` ...),
``Switch``, ``RunOnce`` that skips -- is an error at its line:col.

py_trees' dialect maps ``<Sequence>``, ``<Selector>``/``<Fallback>``, ``<Parallel>``,
every py_trees decorator tag and ``<SubTree ID= name=>`` to their YAML node types; a
``<BehaviorTree>``'s attributes are the template's default ports;
``<EternalGuard key= op= value=>`` (vinum's form of eternal_guard) reads ``value`` as
a YAML scalar; ``<TreeNodesModel>`` is ignored.
"""

from __future__ import annotations

from typing import Any
from xml.parsers import expat

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.tree.btcpp import (
    BUILTIN_LEAVES,
    CONTROLS,
    DECORATOR_PORTS,
    DECORATOR_TYPES,
    SCRIPT_ATTRIBUTES,
    UNSUPPORTED,
)
from vinum_bt.tree.kinds import COMPOSITES, DECORATORS_BY_TAG
from vinum_bt.tree.params import yaml_scalar
from vinum_bt.yamlpos import PosDict, PosList

__all__ = ["read_xml_tree", "dialect_of"]


class _Element:
    __slots__ = ("tag", "attrib", "children", "pos")

    def __init__(self, tag: str, attrib: dict[str, str], pos: Position) -> None:
        self.tag, self.attrib, self.pos = tag, attrib, pos
        self.children: list[_Element] = []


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


def _py_trees_node(element: _Element) -> PosDict:
    tag = element.tag
    lowered = tag.lower()
    children = [_py_trees_node(child) for child in element.children]
    fields = _attrs(element)
    if lowered in COMPOSITES:
        node_type = lowered
        fields.append(("children", _sequence(element.pos, children), element.pos))
    elif lowered in DECORATORS_BY_TAG:
        node_type = DECORATORS_BY_TAG[lowered].name
        if lowered == "eternalguard":
            condition = [(k, yaml_scalar(v, str(element.pos)) if k == "value" else v, element.pos) for k, v, _ in fields if k in ("key", "op", "value")]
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


# -- BT.CPP v4 ------------------------------------------------------------------------
_BTCPP_ONLY_TAGS = {*CONTROLS, *DECORATOR_TYPES, *BUILTIN_LEAVES, *UNSUPPORTED} - {"Sequence", "Fallback", "Parallel", "Inverter", "Timeout", "Repeat"}
_BTCPP_ONLY_ATTRS = {"num_cycles", "num_attempts", "msec", "delay_msec", "success_count", "failure_count", "_autoremap", "then_skip", *SCRIPT_ATTRIBUTES}
_PY_TREES_ATTRS = {"memory", "policy", "synchronise", "num_success", "num_failures", "duration"}
_PY_TREES_TAGS = {tag for tag in DECORATORS_BY_TAG if tag not in ("inverter", "timeout", "repeat")} | {"selector"}
_GENERIC_TAGS = ("Action", "Condition", "Control", "Decorator")


class _BtcppReader:
    """BT.CPP v4 elements -> YAML-shaped node data with BT.CPP's meaning; problems are collected."""

    def __init__(self) -> None:
        self.problems: list[Diagnostic] = []

    def fail(self, element: _Element, message: str, hint: str = "") -> None:
        self.problems.append(Diagnostic(element.pos, message, hint))

    def _attributes(self, element: _Element, tag: str, allowed: set[str]) -> dict[str, str]:
        """The element's attributes except ``name``/``ID``; scripts and unknown ones are reported."""
        attrs = {}
        for key, value in element.attrib.items():
            if key in ("name", "ID"):
                continue
            if key in SCRIPT_ATTRIBUTES:
                self.fail(
                    element,
                    f'<{tag}> has the pre/post condition {key}="{value}": BT.CPP scripts have no vinum form (a tree file never holds code)',
                    "express it with nodes, e.g. a CheckValue leaf",
                )
            elif key not in allowed:
                hint = closest(key, allowed) or (f"<{tag}> takes: {', '.join(sorted(allowed))}" if allowed else f"<{tag}> takes no attributes")
                self.fail(element, f"unknown attribute '{key}' of BT.CPP's <{tag}>", hint)
            else:
                attrs[key] = value
        return attrs

    def _int(self, element: _Element, tag: str, port: str, text: str) -> int | None:
        try:
            return int(text)
        except ValueError:
            self.fail(element, f"{port} of <{tag}> must be a whole number, not {text!r}")
            return None

    def node(self, element: _Element) -> PosDict | None:
        tag = element.tag
        if tag in _GENERIC_TAGS:
            tag = element.attrib.get("ID", "")
            if not tag:
                self.fail(element, f"<{element.tag}> needs an ID attribute (the node type)")
                return None
        children = [c for c in (self.node(child) for child in element.children) if c is not None]
        name = [("name", element.attrib["name"], element.pos)] if "name" in element.attrib else []
        if tag in UNSUPPORTED:
            self.fail(element, f"BT.CPP's <{tag}> has no faithful vinum form ({UNSUPPORTED[tag]})")
            return None
        if tag in CONTROLS:
            fields = self._control(element, tag, children)
        elif tag in DECORATOR_TYPES:
            fields = self._decorator(element, tag, children)
        elif tag == "SubTree":
            fields = self._subtree(element)
        elif tag in BUILTIN_LEAVES:
            self._attributes(element, tag, set())
            return _mapping(element.pos, [(BUILTIN_LEAVES[tag], _mapping(element.pos, name), element.pos)])
        else:
            ports = [(k, v, element.pos) for k, v in self._attributes(element, tag, set(element.attrib)).items()]
            leaf: list[tuple[str, Any, Position]] = [("ports", _mapping(element.pos, ports), element.pos)] if ports else []
            if children:
                leaf.append(("children", _sequence(element.pos, children), element.pos))
            return _mapping(element.pos, [(tag, _mapping(element.pos, name + leaf), element.pos)])
        if fields is None:
            return None
        vinum_type, items = fields
        return _mapping(element.pos, [(vinum_type, _mapping(element.pos, name + items), element.pos)])

    def _control(self, element: _Element, tag: str, children: list[PosDict]) -> tuple[str, list] | None:
        vinum_type, fixed = CONTROLS[tag]
        items = [(k, v, element.pos) for k, v in fixed.items()]
        if tag == "Parallel":
            attrs = self._attributes(element, tag, {"success_count", "failure_count"})
            success = self._int(element, tag, "success_count", attrs.get("success_count", "-1"))
            failure = self._int(element, tag, "failure_count", attrs.get("failure_count", "1"))
            if success is None or failure is None:
                return None
            n = len(element.children)
            if failure != 1 and not (n == 1 and failure == -1):
                self.fail(element, f'<Parallel failure_count="{failure}"> has no py_trees form: py_trees\' parallel fails as soon as one child fails', 'write failure_count="1"')
                return None
            if success in (-1, n):
                items.append(("policy", "success_on_all", element.pos))
            elif success == 1:
                items.append(("policy", "success_on_one", element.pos))
            else:
                self.fail(
                    element, f'<Parallel success_count="{success}"> has no py_trees form: py_trees\' parallel succeeds on one child or on all', 'write success_count="1" or "-1"'
                )
                return None
        else:
            self._attributes(element, tag, set())
        items.append(("children", _sequence(element.pos, children), element.pos))
        return vinum_type, items

    def _decorator(self, element: _Element, tag: str, children: list[PosDict]) -> tuple[str, list] | None:
        ports = DECORATOR_PORTS.get(tag, {})
        attrs = self._attributes(element, tag, {*ports, "then_skip"} if tag == "RunOnce" else set(ports))
        items: list[tuple[str, Any, Position]] = []
        if tag == "RunOnce":
            if attrs.get("then_skip", "true").lower() not in ("false", "0"):
                self.fail(
                    element,
                    "<RunOnce> with then_skip true returns SKIPPED after its first run, a status py_trees does not have",
                    'write then_skip="false" (it then repeats the first result)',
                )
                return None
            items.append(("policy", "on_completion", element.pos))
        for port, (pname, scale) in ports.items():
            if port not in attrs:
                self.fail(element, f"<{tag}> needs the port {port}")
                return None
            text = attrs[port]
            if text.startswith("{") or scale == 1:
                if text.startswith("{") and scale != 1:
                    self.fail(element, f"{port} of <{tag}> is wired to {text}; vinum needs it as a literal number of milliseconds", "write the number")
                    return None
                number = self._int(element, tag, port, text) if not text.startswith("{") else text
                if number is None:
                    return None
                if tag == "RetryUntilSuccessful" and isinstance(number, int) and number < 1:
                    self.fail(
                        element,
                        f'<RetryUntilSuccessful num_attempts="{number}"> has no py_trees form (py_trees\' retry gives up after a number of attempts)',
                        "write a count of 1 or more",
                    )
                    return None
                if tag == "Repeat" and isinstance(number, int) and number < 1 and number != -1:
                    self.fail(element, f'<Repeat num_cycles="{number}"> has no py_trees form', "write -1 or a count of 1 or more")
                    return None
                items.append((pname, number, element.pos))
                continue
            msec = self._int(element, tag, port, text)
            if msec is None:
                return None
            items.append((pname, msec / scale, element.pos))
        if len(children) == 1:
            items.append(("child", children[0], element.pos))
        elif len(element.children) != 1:
            self.fail(element, f"BT.CPP's <{tag}> must have exactly one child node")
            return None
        return DECORATOR_TYPES[tag], items

    def _subtree(self, element: _Element) -> tuple[str, list] | None:
        items: list[tuple[str, Any, Position]] = [("id", element.attrib.get("ID", ""), element.pos)]
        ports = []
        for key, value in element.attrib.items():
            if key in ("ID", "name"):
                continue
            if key == "_autoremap":
                if value.lower() in ("true", "1"):
                    items.append(("autoremap", True, element.pos))
                elif value.lower() not in ("false", "0"):
                    self.fail(element, f"_autoremap must be true or false, not {value!r}")
            elif key.startswith("_"):
                why = "a pre/post condition: BT.CPP scripts have no vinum form" if key in SCRIPT_ATTRIBUTES else "not a port"
                self.fail(element, f'<SubTree> attribute {key}="{value}" is {why}')
                return None
            else:
                ports.append((key, "{" + key + "}" if value == "{=}" else value, element.pos))
        if ports:
            items.append(("ports", _mapping(element.pos, ports), element.pos))
        return "subtree", items

    def template_ports(self, model: _Element | None, template_id: str) -> PosDict | None:
        """A template's default ports: the ``default`` values of its ``<TreeNodesModel><SubTree>`` ports."""
        if model is None:
            return None
        for entry in model.children:
            if entry.tag == "SubTree" and entry.attrib.get("ID") == template_id:
                ports = [
                    (p.attrib["name"], p.attrib["default"], p.pos)
                    for p in entry.children
                    if p.tag in ("input_port", "output_port", "inout_port") and "name" in p.attrib and "default" in p.attrib
                ]
                return _mapping(entry.pos, ports) if ports else None
        return None


def _markers(element: _Element) -> tuple[list[tuple[str, Position]], list[tuple[str, Position]]]:
    """What in ``element`` (and below) only py_trees' dialect uses, and what only BT.CPP's does."""
    py_trees_marks: list[tuple[str, Position]] = []
    btcpp_marks: list[tuple[str, Position]] = []
    stack = [element]
    while stack:
        node = stack.pop()
        stack.extend(reversed(node.children))
        if node.tag == "BehaviorTree" and set(node.attrib) - {"ID"}:
            py_trees_marks.append((f"attributes on <BehaviorTree ID='{node.attrib.get('ID', '')}'>", node.pos))
        if node.tag == "TreeNodesModel":
            btcpp_marks.extend((f"<TreeNodesModel><SubTree ID='{e.attrib.get('ID', '')}'> ports", e.pos) for e in node.children if e.tag == "SubTree" and e.children)
            continue
        if node.tag.lower() in _PY_TREES_TAGS and not (node.tag in _GENERIC_TAGS and "ID" in node.attrib):
            py_trees_marks.append((f"<{node.tag}>", node.pos))
        elif node.tag in _BTCPP_ONLY_TAGS:
            btcpp_marks.append((f"<{node.tag}>", node.pos))
        if node.tag.lower() in (*COMPOSITES, *DECORATORS_BY_TAG, "fallback"):
            py_trees_marks.extend((f"{a}= on <{node.tag}>", node.pos) for a in node.attrib if a in _PY_TREES_ATTRS)
        btcpp_marks.extend((f"{a}= on <{node.tag}>", node.pos) for a in node.attrib if a in _BTCPP_ONLY_ATTRS)
    return py_trees_marks, btcpp_marks


def dialect_of(root: _Element) -> str:
    """``py_trees`` or ``btcpp``: the XML dialect the document under ``root`` is written in."""
    py_trees_marks, btcpp_marks = _markers(root)
    if py_trees_marks and btcpp_marks:
        (what_py, pos_py), (what_bt, pos_bt) = py_trees_marks[0], btcpp_marks[0]
        raise VinumError(
            [Diagnostic(pos_bt, f"the file mixes the two XML dialects: {what_bt} is BT.CPP's, but {what_py} (at {pos_py}) is py_trees'", "write the whole file in one of them")]
        )
    return "py_trees" if py_trees_marks else "btcpp"


def _tree_root(bt: _Element, reader: _BtcppReader | None) -> PosDict | None:
    if len(bt.children) != 1:
        raise VinumError([Diagnostic(bt.pos, f"<BehaviorTree ID='{bt.attrib.get('ID', '')}'> must have exactly one child node")])
    return reader.node(bt.children[0]) if reader is not None else _py_trees_node(bt.children[0])


def read_xml_tree(text: str, path: str) -> PosDict:
    """Parse tree XML ``text`` (BT.CPP v4 or py_trees' dialect) into YAML-shaped positioned data."""
    root = _parse(text, path)
    if root.tag != "root":
        raise VinumError([Diagnostic(root.pos, f"the XML root element must be <root>, not <{root.tag}>")])
    trees = [e for e in root.children if e.tag == "BehaviorTree"]
    problems = [Diagnostic(e.pos, "<BehaviorTree> needs an ID attribute") for e in trees if "ID" not in e.attrib]
    if problems:
        raise VinumError(problems)
    main_id = root.attrib.get("main_tree_to_execute") or (trees[0].attrib["ID"] if len(trees) == 1 else "")
    items: list[tuple[str, Any, Position]] = [("name", main_id, root.pos)] if main_id else []
    imports = [e.attrib.get("src") or e.attrib.get("file") or e.attrib.get("path") or "" for e in root.children if e.tag.lower() in ("import", "include")]
    if imports:
        items.append(("imports", _sequence(root.pos, imports), root.pos))
    reader = _BtcppReader() if dialect_of(root) == "btcpp" else None
    model = next((e for e in root.children if e.tag == "TreeNodesModel"), None)
    templates = []
    for bt in trees:
        if bt.attrib["ID"] == main_id:
            items.append(("tree", _tree_root(bt, reader), bt.pos))
            continue
        fields: list[tuple[str, Any, Position]] = [("tree", _tree_root(bt, reader), bt.pos)]
        if reader is not None:
            ports = reader.template_ports(model, bt.attrib["ID"])
            if ports is not None:
                fields.insert(0, ("ports", ports, ports.pos))
        elif _attrs(bt, ("ID",)):
            fields.insert(0, ("ports", _mapping(bt.pos, _attrs(bt, ("ID",))), bt.pos))
        templates.append((bt.attrib["ID"], _mapping(bt.pos, fields), bt.pos))
    if reader is not None and reader.problems:
        raise VinumError(reader.problems)
    if templates:
        items.append(("subtrees", _mapping(root.pos, templates), root.pos))
    if main_id and not any(k == "tree" for k, _, _ in items) and trees:
        raise VinumError([Diagnostic(root.pos, f"main_tree_to_execute '{main_id}' names no <BehaviorTree>")])
    return _mapping(root.pos, items)
