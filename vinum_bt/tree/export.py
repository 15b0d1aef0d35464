"""Write a loaded tree back out: as XML in one of two dialects, or as YAML.

``vinum convert`` uses these. All write the tree *as loaded*: params are already
substituted and imported subtrees are inlined, so the output stands alone.

:func:`to_xml` writes one of the two XML dialects that share ``<root BTCPP_format="4">``:

* ``btcpp`` (the default): BehaviorTree.CPP v4's own node library, what BT.CPP loads and
  Groot2 users write (:mod:`~vinum_bt.tree.btcpp` holds the mapping);
* ``py_trees``: what ``py_trees.parsers.behaviour_tree_xml`` reads -- py_trees' class
  names with their constructor parameters (``<Selector memory=...>``, ``<Retry
  num_failures=...>``), each subtree's default ports as attributes of its
  ``<BehaviorTree>``, and a ``<TreeNodesModel>`` of the leaves and decorators. Two
  vinum extensions are written in a form only vinum reads back: ``eternal_guard``
  (``<EternalGuard key= op= value=>``) and a parallel's ``synchronise="false"``; the
  BT.CPP-only nodes (``sequence_with_memory``, ``delay``, an ``autoremap`` subtree)
  are errors.

:func:`to_yaml` writes the YAML form (literals typed by their ports where that loses
nothing).
"""

from __future__ import annotations

import enum
import xml.etree.ElementTree as ET
from typing import Any

import yaml

from vinum_bt.errors import Diagnostic, VinumError
from vinum_bt.tree.btcpp import port_model, to_btcpp_xml
from vinum_bt.tree.kinds import (
    COMPOSITES,
    DECORATORS,
    NOT_IN_PY_TREES_XML,
    convert_literal,
    literal_text,
)
from vinum_bt.tree.nodes import key_name
from vinum_bt.tree.params import yaml_scalar
from vinum_bt.tree.spec import NodeSpec, TreeSpec
from vinum_bt.tree.wiring import port_texts

__all__ = ["to_xml", "to_yaml", "DIALECTS"]

DIALECTS = ("btcpp", "py_trees")


def _param_text(value: Any) -> str:
    if isinstance(value, enum.Enum):
        return value.name
    return value if isinstance(value, str) else literal_text(value)


def _xml_node(node: NodeSpec, parent: ET.Element) -> None:
    attrs = {"name": node.name} if node.name else {}
    if node.kind == "subtree":
        ET.SubElement(parent, "SubTree", {"ID": node.subtree_id, **attrs, **port_texts(node.ports)})
        return
    if node.kind == "leaf":
        ET.SubElement(parent, node.type, {**attrs, **port_texts(node.ports)})
        return
    if node.kind == "composite":
        kind = COMPOSITES[node.type]
        values = {p: node.args.get(p, info.default) for p, info in kind.params.items()}
        if node.type == "parallel" and values["synchronise"]:
            del values["synchronise"]
        element = ET.SubElement(parent, kind.xml_tag, {**attrs, **{k: _param_text(v) for k, v in values.items()}})
    else:
        params = dict(node.args)
        condition = params.pop("condition", None)
        if condition is not None:
            params.update(key=condition["key"], op=condition["op"])
            if condition["op"] != "exists":
                params["value"] = condition["value"]
        texts = {k: _param_text(v) for k, v in params.items()}
        element = ET.SubElement(parent, DECORATORS[node.type].xml_tag, {**attrs, **texts})
    for child in node.children:
        _xml_node(child, element)


def _nodes_model(spec: TreeSpec, root: ET.Element) -> None:
    model = ET.SubElement(root, "TreeNodesModel")
    nodes = [spec.root, *(t.root for t in spec.subtrees.values())]
    used = {(n.kind, n.type) for top in nodes for n in top.walk()}
    for kind, node_type in sorted(used):
        if kind == "leaf":
            cls = spec.catalogue[node_type]
            element = ET.SubElement(model, "Action", {"ID": node_type})
            port_model(element, "input", cls.input_ports())
            port_model(element, "output", cls.output_ports())
        elif kind == "decorator":
            decorator = DECORATORS[node_type]
            element = ET.SubElement(model, "Decorator", {"ID": decorator.xml_tag})
            names = ("key", "op", "value") if node_type == "eternal_guard" else decorator.params
            for pname in names:
                ET.SubElement(element, "input_port", {"name": pname})
        elif node_type == "selector":
            ET.SubElement(model, "Control", {"ID": "Selector"})


def _check_py_trees(spec: TreeSpec) -> None:
    tops = [spec.root, *(t.root for t in spec.subtrees.values())]
    problems = [
        Diagnostic(n.pos, f"{n.type} is a BT.CPP node py_trees' XML parser does not know", "write `--dialect btcpp`")
        for top in tops
        for n in top.walk()
        if n.type in NOT_IN_PY_TREES_XML
    ] + [
        Diagnostic(n.pos, "a subtree with `autoremap` (BT.CPP's _autoremap) has no py_trees XML form", "write `--dialect btcpp`, or pass its ports explicitly")
        for top in tops
        for n in top.walk()
        if n.kind == "subtree" and n.args.get("autoremap")
    ]
    if problems:
        raise VinumError(problems)


def to_xml(spec: TreeSpec, dialect: str = "btcpp") -> str:
    """The tree as an XML document (text) in ``dialect``: ``btcpp`` (BT.CPP v4) or ``py_trees``."""
    if dialect not in DIALECTS:
        raise ValueError(f"unknown XML dialect {dialect!r}")
    if spec.name in spec.subtrees:
        raise VinumError(
            f"the tree's name '{spec.name}' is also a subtree name; BT.CPP XML needs distinct IDs",
            hint="rename the tree (`name:`) or the subtree",
        )
    if dialect == "btcpp":
        return to_btcpp_xml(spec)
    _check_py_trees(spec)
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": spec.name})
    _xml_node(spec.root, ET.SubElement(root, "BehaviorTree", {"ID": spec.name}))
    for template in spec.subtrees.values():
        _xml_node(template.root, ET.SubElement(root, "BehaviorTree", {"ID": template.id, **port_texts(template.ports)}))
    _nodes_model(spec, root)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _typed(value: Any, target: Any) -> Any:
    """``value`` as YAML should show it: an XML string becomes a typed literal when nothing is lost."""
    if not isinstance(value, str) or key_name(value):
        return value
    ok, converted = convert_literal(value, target) if target is not None else (True, yaml_scalar(value))
    if ok and isinstance(converted, (bool, int, float, str, list)) and not isinstance(converted, enum.Enum):
        try:
            if literal_text(converted) == value:
                return converted
        except ValueError:
            pass
    return value


def _yaml_node(node: NodeSpec, spec: TreeSpec) -> dict[str, Any]:
    body: dict[str, Any] = {"name": node.name} if node.name else {}
    if node.kind == "subtree":
        body["id"] = node.subtree_id
        if node.args.get("autoremap"):
            body["autoremap"] = True
        if node.ports:
            body["ports"] = {k: _typed(v, None) for k, v in node.ports.items()}
        return {"subtree": body}
    if node.kind == "leaf":
        cls = spec.catalogue[node.type]
        if node.ports:
            body["ports"] = {k: _typed(v, cls.get_port_type(k)) for k, v in node.ports.items()}
        return {node.type: body}
    args = dict(node.args)
    if node.kind == "composite":  # written out in full, as both XML dialects do, so every form reads back alike
        args = {p: node.args.get(p, info.default) for p, info in COMPOSITES[node.type].params.items()}
        if args.get("synchronise") is True:
            del args["synchronise"]
    for pname, value in args.items():
        body[pname] = value.name if isinstance(value, enum.Enum) else value
    if node.kind == "composite":
        body["children"] = [_yaml_node(child, spec) for child in node.children]
    else:
        body["child"] = _yaml_node(node.children[0], spec)
    return {node.type: body}


def _plain(value: Any) -> Any:
    """Plain dicts and lists (positioned ones are subclasses, which safe_dump refuses)."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def to_yaml(spec: TreeSpec) -> str:
    """The tree as a YAML tree file (text)."""
    doc: dict[str, Any] = {"name": spec.name}
    if spec.description:
        doc["description"] = spec.description
    if spec.defaults:
        doc["defaults"] = dict(spec.defaults)
    if spec.subtrees:
        doc["subtrees"] = {}
        for template in spec.subtrees.values():
            entry: dict[str, Any] = {}
            if template.ports:
                entry["ports"] = {k: _typed(v, None) for k, v in template.ports.items()}
            entry["tree"] = _yaml_node(template.root, spec)
            doc["subtrees"][template.id] = entry
    doc["tree"] = _yaml_node(spec.root, spec)
    return yaml.safe_dump(_plain(doc), sort_keys=False, default_flow_style=False, allow_unicode=True)
