"""Parse the node mappings of a tree file into :class:`~vinum_bt.tree.spec.NodeSpec`.

Every node is a mapping with exactly one key, its type; the value holds its fields
(``name``, ``children``/``child``, composite and decorator parameters, ``ports``). A
bare string is a leaf without fields (``- Succeed``), and ``subtree: NAME`` is short
for ``subtree: {id: NAME}``. Each problem is reported at its ``line:col`` and parsing
goes on, so one run lists every problem of a file.
"""

from __future__ import annotations

import re
from typing import Any

from py_trees.parsers.behaviour_tree_xml import is_key

from vinum_bt.errors import Position, closest
from vinum_bt.tree.kinds import (
    COMPOSITES,
    CONDITION_OPS,
    DECORATORS,
    PARALLEL_POLICIES,
    PARAM_RANGES,
    LiteralError,
    ParamInfo,
    convert_literal,
    literal_text,
    range_problem,
    type_name,
)
from vinum_bt.tree.report import Report
from vinum_bt.tree.spec import Catalogue, LeafClass, NodeSpec
from vinum_bt.validate import short_repr
from vinum_bt.yamlpos import PosDict, PosList, position_of

__all__ = ["NodeParser", "key_name", "KEY_NAME"]

KEY_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*(/[A-Za-z_][A-Za-z0-9_-]*)*$")
_REF_HINT = 'a blackboard reference is one name in braces, e.g. "{goal}" or "{vine/pose}"'


def key_name(value: Any) -> str | None:
    """The key of a well-formed ``"{key}"`` reference, else None (no errors raised)."""
    if not isinstance(value, str) or "{" not in value and "}" not in value:
        return None
    try:
        match = is_key(value)
    except ValueError:
        return None
    return match.group(1) if match and KEY_NAME.match(match.group(1)) else None


def finite_name(expected: str) -> str:
    """A type name as a message states it: ``float`` values must be finite."""
    return f"a finite {expected}" if expected == "float" else expected


def _empty(pos: Position) -> PosDict:
    body = PosDict()
    body.pos, body.key_pos, body.value_pos = pos, {}, {}
    return body


class NodeParser:
    """Turns raw node data into NodeSpecs against a behaviour catalogue, reporting problems."""

    def __init__(self, catalogue: Catalogue, report: Report) -> None:
        self.catalogue = catalogue
        self.report = report
        self.all_types = sorted([*COMPOSITES, *DECORATORS, "subtree", *catalogue])

    # -- values -------------------------------------------------------------------------
    def check_ref(self, value: Any, where: Position) -> bool:
        """True when ``value`` is a blackboard reference; reports a malformed one."""
        if not isinstance(value, str) or ("{" not in value and "}" not in value):
            return False
        try:
            match = is_key(value)
        except ValueError:
            match = None
        if match is None:
            self.report.error(where, f"malformed blackboard reference '{value}'", _REF_HINT)
        elif match.group(1).startswith("/"):
            self.report.error(
                where,
                f"absolute key in '{value}': references are relative to the subtree namespace",
                "write it without the leading '/' at the top level, or pass it in through subtree ports",
            )
        elif not KEY_NAME.match(match.group(1)):
            self.report.error(where, f"malformed blackboard reference '{value}': bad key name", _REF_HINT)
        return True

    def check_literal(self, value: Any, where: Position, what: str) -> bool:
        """True when ``value`` can be written as a py_trees literal; reports it otherwise."""
        try:
            literal_text(value)
        except LiteralError as exc:
            self.report.error(where, f"{what}: {exc}")
            return False
        return True

    def _name(self, body: PosDict) -> str | None:
        name = body.get("name")
        if name is None:
            return None
        if not isinstance(name, str) or not name:
            self.report.error(body.pos_of("name"), f"a node name must be a non-empty string, not {name!r}")
            return None
        return name

    def _unknown_fields(self, body: PosDict, allowed: set[str], what: str, noun: str = "field") -> None:
        for key in body:
            if key not in allowed:
                hint = closest(str(key), allowed) or f"{what} takes: {', '.join(sorted(allowed))}"
                self.report.error(body.key_pos_of(key), f"unknown {noun} '{key}' of {what}", hint)

    def _params(self, body: PosDict, params: dict[str, ParamInfo], node: NodeSpec, what: str) -> None:
        for pname, info in params.items():
            if pname not in body:
                if info.required:
                    self.report.error(node.pos, f"{what} needs the parameter '{pname}'", f"add `{pname}: ...`")
                continue
            value, where = body[pname], body.pos_of(pname)
            node.arg_pos[pname] = where
            if pname == "condition" and node.type == "eternal_guard":
                self._condition(value, where, node)
                continue
            if self.check_ref(value, where):
                if key_name(value) is not None:
                    node.args[pname] = value  # wired to a subtree port: resolved when expanded
                continue
            if not self.check_literal(value, where, f"parameter '{pname}' of {what}"):
                continue
            ok, converted = convert_literal(literal_text(value), info.type)
            if ok and pname == "policy" and node.type == "parallel" and converted not in PARALLEL_POLICIES:
                ok = False
            if not ok:
                expected = " or ".join(PARALLEL_POLICIES) if pname == "policy" and node.type == "parallel" else ""
                expected = expected or type_name(info.type)
                self.report.error(where, f"parameter '{pname}' of {what} must be {finite_name(expected)}, not {short_repr(value)}")
                continue
            problem = range_problem(PARAM_RANGES, (node.type, pname), converted)
            if problem:
                self.report.error(where, f"parameter '{pname}' of {what} {problem}")
                continue
            node.args[pname] = converted

    def _condition(self, value: Any, where: Position, node: NodeSpec) -> None:
        if not isinstance(value, PosDict):
            self.report.error(where, "eternal_guard's condition must be a mapping {key, op, value}")
            return
        self._unknown_fields(value, {"key", "op", "value"}, "an eternal_guard condition")
        key, op = value.get("key"), value.get("op", "==")
        if not isinstance(key, str) or not key:
            self.report.error(value.pos_of("key"), 'the condition needs a blackboard `key:` (a name or "{key}")')
            return
        if self.check_ref(key, value.pos_of("key")) and key_name(key) is None:
            return
        if op not in CONDITION_OPS:
            hint = f"ops: {' '.join(CONDITION_OPS)}"
            self.report.error(value.pos_of("op"), f"unknown comparison op {op!r}", hint)
            return
        if op != "exists" and "value" not in value:
            self.report.error(value.pos, f"the condition with op '{op}' needs a `value:`")
            return
        node.args["condition"] = {"key": key, "op": op, "value": value.get("value")}

    # -- nodes --------------------------------------------------------------------------
    def parse(self, raw: Any, where: Position) -> NodeSpec | None:
        """One node (and everything below it), or None when it is too broken to use."""
        where = position_of(raw, where)
        if isinstance(raw, str):
            node_type, type_pos, body = raw, where, _empty(where)
        elif isinstance(raw, PosDict) and len(raw) == 1:
            node_type = next(iter(raw))
            type_pos, body = raw.key_pos_of(node_type), raw[node_type]
            if body is None:
                body = _empty(raw.pos_of(node_type))
        else:
            got = (
                "an empty mapping" if isinstance(raw, PosDict) and not raw else (f"a mapping with {len(raw)} keys" if isinstance(raw, PosDict) else f"{type(raw).__name__} {raw!r}")
            )
            self.report.error(where, f"a node must be a mapping with exactly one key, its type; got {got}", "write e.g. `- sequence: {children: [...]}`")
            return None
        if not isinstance(node_type, str):
            self.report.error(type_pos, f"a node type must be a name, not {node_type!r}")
            return None
        if node_type == "subtree" and isinstance(body, str):
            body = PosDict({"id": body})
            body.pos, body.key_pos, body.value_pos = type_pos, {"id": type_pos}, {"id": type_pos}
        if not isinstance(body, PosDict):
            self.report.error(position_of(body, type_pos), f"the fields of '{node_type}' must be a mapping")
            return None
        if node_type in COMPOSITES:
            return self._composite(node_type, body, type_pos)
        if node_type in DECORATORS:
            return self._decorator(node_type, body, type_pos)
        if node_type == "subtree":
            return self._subtree(body, type_pos)
        if node_type in self.catalogue:
            return self._leaf(node_type, body, type_pos)
        hint = closest(node_type, self.all_types) or "see `vinum behaviours` for the leaf types"
        self.report.error(type_pos, f"unknown node type '{node_type}'", hint)
        return None

    def _children(self, body: PosDict, node: NodeSpec) -> None:
        children = body["children"]
        if not isinstance(children, PosList):
            self.report.error(body.pos_of("children"), f"`children` of {node.type} must be a list of nodes")
            return
        for i, raw in enumerate(children):
            child = self.parse(raw, children.pos_of(i))
            if child is not None:
                node.children.append(child)

    def _composite(self, node_type: str, body: PosDict, pos: Position) -> NodeSpec:
        kind = COMPOSITES[node_type]
        node = NodeSpec("composite", node_type, pos, self._name(body))
        self._unknown_fields(body, {"name", "children", *kind.params}, node_type)
        self._params(body, kind.params, node, node_type)
        if "children" not in body:
            self.report.error(pos, f"{node_type} needs `children:` (a list of nodes)")
        else:
            self._children(body, node)
        return node

    def _decorator(self, node_type: str, body: PosDict, pos: Position) -> NodeSpec:
        kind = DECORATORS[node_type]
        node = NodeSpec("decorator", node_type, pos, self._name(body))
        self._unknown_fields(body, {"name", "child", *kind.params}, f"decorator '{node_type}'", "parameter")
        self._params(body, kind.params, node, f"decorator '{node_type}'")
        if "child" not in body:
            self.report.error(pos, f"decorator '{node_type}' needs exactly one `child:` node")
        else:
            child = self.parse(body["child"], body.pos_of("child"))
            if child is not None:
                node.children.append(child)
        return node

    def _subtree(self, body: PosDict, pos: Position) -> NodeSpec:
        node = NodeSpec("subtree", "subtree", pos, self._name(body))
        self._unknown_fields(body, {"id", "name", "ports", "autoremap"}, "subtree")
        if "autoremap" in body:
            if not isinstance(body["autoremap"], bool):
                self.report.error(body.pos_of("autoremap"), f"`autoremap` must be true or false, not {body['autoremap']!r}")
            elif body["autoremap"]:
                node.args["autoremap"] = True
                node.arg_pos["autoremap"] = body.pos_of("autoremap")
        subtree_id = body.get("id")
        if not isinstance(subtree_id, str) or not subtree_id:
            self.report.error(body.pos_of("id") if "id" in body else pos, "subtree needs `id:` (a template name)")
        else:
            node.subtree_id = subtree_id
        self.ports_of(body, node, None)
        return node

    def _leaf(self, node_type: str, body: PosDict, pos: Position) -> NodeSpec:
        cls = self.catalogue[node_type]
        node = NodeSpec("leaf", node_type, pos, self._name(body))
        self._unknown_fields(body, {"name", "ports"}, node_type)
        self.ports_of(body, node, cls)
        written = body.get("ports")
        given = set(written) if isinstance(written, PosDict) else set()
        for port, info in cls.input_ports().items():
            if info.required and not info.has_default and port not in given:
                self.report.error(pos, f"missing required port '{port}' of {node_type}", f"add `ports: {{{port}: ...}}`")
        return node

    def ports_of(self, body: PosDict, node: NodeSpec, cls: LeafClass | None) -> None:
        """Read ``ports:`` of a leaf (checked against ``cls``) or of a subtree instance/template."""
        ports = body.get("ports")
        if ports is None:
            return
        if not isinstance(ports, PosDict):
            self.report.error(body.pos_of("ports"), "`ports` must be a mapping of port name to value")
            return
        inputs = cls.input_ports() if cls is not None else {}
        outputs = cls.output_ports() if cls is not None else {}
        for port, value in ports.items():
            where = ports.pos_of(port)
            if not isinstance(port, str):
                self.report.error(ports.key_pos_of(port), f"a port name must be a string, not {port!r}")
                continue
            if cls is not None and port not in inputs and port not in outputs:
                names = [*inputs, *outputs]
                hint = closest(port, names) or (f"ports of {node.type}: {', '.join(names)}" if names else "it has no ports")
                self.report.error(ports.key_pos_of(port), f"unknown port '{port}' of {node.type}", hint)
                continue
            is_ref = self.check_ref(value, where)
            if is_ref and key_name(value) is None:
                continue  # malformed: reported
            if not is_ref:
                if port in outputs:
                    self.report.error(where, f"output port '{port}' of {node.type} needs a {{key}} to write to, not the literal {value!r}", f'e.g. "{{{port}}}"')
                    continue
                if not self.check_literal(value, where, f"port '{port}'"):
                    continue
            node.ports[port] = value
            node.port_pos[port] = where
