"""A JSON Schema of the tree format, generated from the behaviour catalogue.

``vinum schema -o tree.schema.json`` writes it; point a YAML language server at it
(``# yaml-language-server: $schema=tree.schema.json``) and an editor completes node
types, fields and port names, and flags wrong literal types, while a tree is written.
The schema knows everything local to one node (types, fields, ports, literal types);
what needs the whole file (subtree names, params, wiring) is checked by
``vinum validate``.
"""

from __future__ import annotations

from typing import Any, get_args, get_origin

from vinum_bt.tree.kinds import COMPOSITES, CONDITION_OPS, DECORATORS, PARALLEL_POLICIES, ParamInfo, choices_of, type_name
from vinum_bt.tree.loader import TOP_LEVEL_KEYS
from vinum_bt.tree.registry import first_doc_line
from vinum_bt.tree.spec import Catalogue, LeafClass

__all__ = ["tree_schema"]

_NODE = {"$ref": "#/$defs/node"}
# A string that is (or contains) a blackboard reference or a ${param}: resolved later.
_DEFERRED = {"type": "string", "pattern": r"^\{[^{}]+\}$|\$\{[^}]*\}"}
_JSON_TYPES = {bool: "boolean", int: "integer", float: "number", str: "string"}


def _literal_schema(tp: Any) -> dict[str, Any]:
    """What a literal of type ``tp`` may look like in YAML ({} when anything goes)."""
    if choices_of(tp):
        return {"enum": choices_of(tp)}
    if tp in _JSON_TYPES:
        return {"type": _JSON_TYPES[tp]}
    origin = get_origin(tp)
    if origin is list:
        args = get_args(tp)
        return {"type": "array", "items": _literal_schema(args[0]) if args else {}}
    if tp is list:
        return {"type": "array"}
    members = [a for a in get_args(tp) if a is not type(None)]
    if members and all(m in _JSON_TYPES for m in members):
        return {"type": sorted({_JSON_TYPES[m] for m in members})}
    return {}


def _value_schema(tp: Any, description: str = "") -> dict[str, Any]:
    literal = _literal_schema(tp)
    schema: dict[str, Any] = {"anyOf": [_DEFERRED, literal]} if literal else {}
    if description:
        schema["description"] = description
    return schema


def _param_schema(info: ParamInfo) -> dict[str, Any]:
    schema = _value_schema(info.type, info.description)
    if info.type is dict:  # eternal_guard's condition
        schema = {
            "type": "object",
            "properties": {"key": {"type": "string"}, "op": {"enum": list(CONDITION_OPS)}, "value": {}},
            "required": ["key"],
            "additionalProperties": False,
        }
    return schema


def _node_schema(node_type: str, body: dict[str, Any], description: str = "", nullable: bool = False) -> dict:
    body = {"type": ["object", "null"] if nullable else "object", "additionalProperties": False, **body}
    return {
        "type": "object",
        "properties": {node_type: body},
        "required": [node_type],
        "additionalProperties": False,
        **({"description": description} if description else {}),
    }


def _leaf_schema(name: str, cls: LeafClass) -> dict:
    ports = {port: _value_schema(info.data_type, f"{type_name(info.data_type)}: {info.description}".rstrip(": ")) for port, info in cls.input_ports().items()}
    ports.update({port: {**_DEFERRED, "description": info.description} for port, info in cls.output_ports().items()})
    required = [p for p, info in cls.input_ports().items() if info.required and not info.has_default]
    ports_schema: dict[str, Any] = {"type": "object", "properties": ports, "additionalProperties": False}
    body: dict[str, Any] = {"properties": {"name": {"type": "string"}, "ports": ports_schema}}
    if required:
        ports_schema["required"] = required
        body["required"] = ["ports"]
    return _node_schema(name, body, first_doc_line(cls), nullable=not required)


def tree_schema(catalogue: Catalogue) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a YAML tree file for this behaviour catalogue."""
    variants = []
    for name, kind in COMPOSITES.items():
        props = {"name": {"type": "string"}, "children": {"type": "array", "items": _NODE}}
        props.update({p: _param_schema(info) for p, info in kind.params.items()})
        if name == "parallel":
            props["policy"] = {"anyOf": [_DEFERRED, {"enum": list(PARALLEL_POLICIES)}]}
        variants.append(_node_schema(name, {"properties": props, "required": ["children"]}))
    for name, decorator in DECORATORS.items():
        props = {"name": {"type": "string"}, "child": _NODE}
        props.update({p: _param_schema(info) for p, info in decorator.params.items()})
        required = ["child", *[p for p, info in decorator.params.items() if info.required]]
        variants.append(_node_schema(name, {"properties": props, "required": required}, first_doc_line(decorator.cls)))
    subtree_body = {
        "properties": {"id": {"type": "string"}, "name": {"type": "string"}, "ports": {"type": "object"}, "autoremap": {"type": "boolean"}},
        "required": ["id"],
    }
    variants.append(
        {
            "anyOf": [
                _node_schema("subtree", subtree_body),
                {"type": "object", "properties": {"subtree": {"type": "string"}}, "required": ["subtree"], "additionalProperties": False},
            ]
        }
    )
    variants.extend(_leaf_schema(name, cls) for name, cls in sorted(catalogue.items()))
    bare = [name for name, cls in sorted(catalogue.items()) if not any(i.required and not i.has_default for i in cls.input_ports().values())]
    variants.append({"enum": bare, "description": "a leaf without fields"})
    top = {
        "name": {"type": "string"},
        "description": {"type": "string"},
        "defaults": {"type": "object", "properties": {"scenario": {"type": "string"}, "profile": {"type": "string"}}, "additionalProperties": False},
        "imports": {"type": "array", "items": {"type": "string"}},
        "params": {"type": "object"},
        "subtrees": {
            "type": "object",
            "additionalProperties": {
                "type": "object",
                "properties": {"ports": {"type": "object"}, "tree": _NODE},
                "required": ["tree"],
                "additionalProperties": False,
            },
        },
        "tree": _NODE,
    }
    assert set(top) == set(TOP_LEVEL_KEYS)
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://vinum-bt.invalid/tree.schema.json",
        "title": "vinum_bt tree file",
        "description": "A py_trees behaviour tree for vinum_bt (see docs/tree-format.md).",
        "type": "object",
        "properties": top,
        "additionalProperties": False,
        "$defs": {"node": {"anyOf": variants}},
    }
