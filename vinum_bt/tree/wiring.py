"""Expand a parsed tree into its plan: names, namespaces and blackboard keys, as py_trees does.

This is where a tree's meaning is fixed. Subtree references are replaced by their
templates, and every name and key is computed with the functions of
``py_trees.parsers.behaviour_tree_xml`` (py_trees 2.6) themselves --
``generate_node_name``, ``build_subtree_remapping``, ``build_port_remappings``,
``resolve_key_remapping`` -- fed with the same attributes an XML file would hold. So a
tree means the same whether written in YAML or in BT.CPP XML:

* a node's name is its parent names joined by ``.`` plus its own (or its type and a
  uuid when it has none); a subtree instance adds its name to the prefix;
* ``{key}`` resolves in the current subtree namespace, through the remappings of the
  subtree instances above it; a literal becomes a ``__const_`` key whose text
  ``setup_ports`` converts to the port's type (checked here first, with a position);
* each subtree instance opens the namespace ``<parent namespace>/<its name>``, except
  one with ``autoremap`` (BT.CPP's ``_autoremap="true"``): it stays in its parent's
  namespace and remappings, its explicit ports remap on top of them, and its
  template's default ports are not applied (BT.CPP applies them only without
  ``_autoremap``). py_trees' parser has no such form; this is BT.CPP's meaning.

It also finds what only the whole tree shows: unknown and recursive subtrees,
duplicate node names, decorator parameters wired to non-constant keys, and required
inputs reading a key that no node of the expanded tree writes (vinum writes the
blackboard only through output ports and the keys ``status_to_blackboard`` and
``for_each`` set, so the expanded tree, imported subtrees included, shows every
writer): such a read fails when the leaf runs, so it is a load error -- or a warning
for a port its leaf lists in ``MAY_READ_UNSET`` (it checks before reading, as
``CheckValue`` fails while its value is unset).
"""

from __future__ import annotations

import uuid
import xml.etree.ElementTree as ET
from typing import Any

import py_trees
from py_trees.parsers.behaviour_tree_xml import (
    add_new_key_to_remapping_table,
    build_port_remappings,
    build_subtree_remapping,
    get_absolute_reference,
    is_key,
    resolve_key_remapping,
)
from py_trees.ports import CONST_PREFIX, decode_const_value
from py_trees.ports_utils import generate_node_name

from vinum_bt.errors import Position, closest
from vinum_bt.tree.kinds import COMPOSITES, DECORATORS, PARAM_RANGES, choices_of, convert_literal, literal_text, range_problem, type_name
from vinum_bt.tree.nodes import finite_name, key_name
from vinum_bt.tree.report import Report
from vinum_bt.tree.spec import Catalogue, NodePlan, NodeSpec, SubtreeEntry, Template

__all__ = ["Expander", "port_texts"]


def port_texts(ports: dict[str, Any]) -> dict[str, str]:
    """Port values as XML attribute strings: references as written, literals as py_trees text."""
    return {k: v if key_name(v) else literal_text(v) for k, v in ports.items()}


def _absolute(key: str) -> str:
    return py_trees.blackboard.Blackboard.absolute_name("/", key)


class Expander:
    """Expands NodeSpecs (with templates) into a NodePlan, reporting what is wrong."""

    def __init__(
        self,
        templates: dict[str, Template],
        catalogue: Catalogue,
        report: Report,
        broken: set[str] = frozenset(),  # type: ignore[assignment]
    ) -> None:
        self.templates = templates
        self.broken = broken
        self.catalogue = catalogue
        self.report = report
        self.const_origin: dict[str, Position] = {}
        self.reads: list[tuple[str, NodeSpec, str, bool]] = []  # key, node, port, may the key be unset
        self.writes: set[str] = set()
        self._template_elems: dict[str, ET.Element] = {}

    def expand(self, root: NodeSpec) -> NodePlan | None:
        """The plan of the tree under ``root`` (None when errors prevent one)."""
        plan = self._expand(root, {}, "/", "", (), ())
        if plan is not None:
            self._check_names(plan)
            self._check_reads()
        return plan

    # -- checks over the whole tree -----------------------------------------------------
    def _check_names(self, plan: NodePlan) -> None:
        seen: dict[str, NodeSpec] = {}
        for node in plan.walk():
            first = seen.setdefault(node.name, node.spec)
            if first is not node.spec:
                self.report.error(
                    node.spec.pos,
                    f"duplicate node name '{node.name}' (also at {first.pos})",
                    "give the nodes (or their parents) distinct names",
                )

    def _check_reads(self) -> None:
        for key, node, port, may_be_unset in self.reads:
            if key not in self.writes:
                ref = node.ports[port]
                report = self.report.warning if may_be_unset else self.report.error
                report(
                    node.port_pos[port],
                    f"port '{port}' of {node.type} reads {ref} (blackboard key '{key}') but no node writes it",
                    f"wire an output port to {ref}, or pass a value into the subtree",
                )

    # -- nodes --------------------------------------------------------------------------
    def _expand(
        self,
        node: NodeSpec,
        table: dict[str, str],
        namespace: str,
        prefix: str,
        stack: tuple[str, ...],
        entered: tuple[SubtreeEntry, ...],
    ) -> NodePlan | None:
        if node.kind == "subtree":
            return self._subtree(node, table, namespace, prefix, stack, entered)
        if node.kind == "leaf":
            return self._leaf(node, table, namespace, prefix, entered)
        kind = COMPOSITES.get(node.type) or DECORATORS[node.type]
        name = generate_node_name(node.name, kind.xml_tag, prefix)
        child_prefix = generate_node_name(node.name, "", prefix, no_uuid=True)
        children = [self._expand(c, table, namespace, child_prefix, stack, ()) for c in node.children]
        kwargs: dict[str, Any] | None
        if node.kind == "composite":
            kwargs = {p: node.args.get(p, info.default) for p, info in kind.params.items()}
        else:
            kwargs = self._decorator_kwargs(node, table, namespace)
        if any(c is None for c in children) or kwargs is None:
            return None
        return NodePlan(node, name, namespace, kind.cls, kwargs, {}, [c for c in children if c], entered)

    def _decorator_kwargs(self, node: NodeSpec, table: dict[str, str], namespace: str) -> dict[str, Any] | None:
        kind = DECORATORS[node.type]
        kwargs: dict[str, Any] = {}
        ok = True
        for pname, value in node.args.items():
            where = node.arg_pos.get(pname, node.pos)
            if pname == "condition":
                kwargs[pname] = dict(value, key=self._read_key(value["key"], table, namespace))
                continue
            if isinstance(value, str) and key_name(value):
                try:
                    resolved = resolve_key_remapping(value, table)
                except (ValueError, RuntimeError):
                    resolved = ""
                if CONST_PREFIX not in resolved:
                    self.report.error(
                        where,
                        f"parameter '{pname}' of decorator '{node.type}' is wired to {value}, which is not a constant given by a subtree port",
                        "decorator parameters are fixed when the tree is built: give a literal or a subtree port value",
                    )
                    ok = False
                    continue
                text = decode_const_value(resolved)
                converted, value = convert_literal(text, kind.params[pname].type)
                problem = range_problem(PARAM_RANGES, (node.type, pname), value) if converted else ""
                if not converted or problem:
                    self.report.error(
                        self.const_origin.get(resolved, where),
                        f"parameter '{pname}' of decorator '{node.type}' " + (problem or f"must be {type_name(kind.params[pname].type)}, not {text[:60]!r}"),
                    )
                    ok = False
                    continue
            kwargs[pname] = value
        if node.type == "status_to_blackboard" and "variable_name" in kwargs:
            self.writes.add(_absolute(kwargs["variable_name"]))
        if node.type == "for_each" and "target_key" in kwargs:
            self.writes.add(_absolute(kwargs["target_key"]))
        return kwargs if ok else None

    def _read_key(self, key: str, table: dict[str, str], namespace: str) -> str:
        if not is_key(key):
            return _absolute(key)
        add_new_key_to_remapping_table(key, table, namespace)
        return resolve_key_remapping(key, table)

    def _leaf(
        self,
        node: NodeSpec,
        table: dict[str, str],
        namespace: str,
        prefix: str,
        entered: tuple[SubtreeEntry, ...],
    ) -> NodePlan | None:
        cls = self.catalogue[node.type]
        name = generate_node_name(node.name, node.type, prefix)
        element = ET.Element(node.type, port_texts(node.ports))
        try:
            remappings = build_port_remappings(element, cls, table, namespace)
        except (ValueError, RuntimeError) as exc:
            self.report.error(node.pos, f"cannot wire the ports of {node.type}: {exc}")
            return None
        inputs, ok = cls.input_ports(), True
        may_read_unset: frozenset[str] = getattr(cls, "MAY_READ_UNSET", frozenset())
        for port, key in remappings.items():
            if port not in inputs:
                self.writes.add(key)
                continue
            info = inputs[port]
            if CONST_PREFIX not in key:
                if info.required and not info.has_default:
                    self.reads.append((key, node, port, port in may_read_unset))
                continue
            text = decode_const_value(key)
            converted, value = convert_literal(text, info.data_type)
            problem = range_problem(getattr(cls, "PORT_RANGES", {}), port, value) if converted else ""
            if problem:
                given_here = not key_name(node.ports[port])
                where = node.port_pos[port] if given_here else self.const_origin.get(key, node.port_pos[port])
                self.report.error(where, f"port '{port}' of {node.type} {problem}")
                ok = False
            elif not converted:
                given_here = not key_name(node.ports[port])
                where = node.port_pos[port] if given_here else self.const_origin.get(key, node.port_pos[port])
                source = "" if given_here else f" (given as {node.ports[port]} through a subtree port)"
                choices = choices_of(info.data_type)
                if choices:
                    expected = f"one of {', '.join(choices)}"
                    hint = closest(text, choices) or f"write {expected}"
                elif _scalar_type(info.data_type):
                    expected, hint = type_name(info.data_type), f"write a {finite_name(type_name(info.data_type))} literal"
                else:
                    expected, hint = type_name(info.data_type), "a value of another type must be wired with a {key}"
                self.report.error(where, f"port '{port}' of {node.type} takes {expected}, not {text[:60]!r}{source}", hint)
                ok = False
        if not ok:
            return None
        return NodePlan(node, name, namespace, cls, {}, remappings, [], entered)

    def _template_element(self, template: Template) -> ET.Element:
        element = self._template_elems.get(template.id)
        if element is None:
            element = ET.Element("BehaviorTree", {"ID": template.id, **port_texts(template.ports)})
            self._template_elems[template.id] = element
        return element

    def _subtree(
        self,
        node: NodeSpec,
        table: dict[str, str],
        namespace: str,
        prefix: str,
        stack: tuple[str, ...],
        entered: tuple[SubtreeEntry, ...],
    ) -> NodePlan | None:
        template = self.templates.get(node.subtree_id)
        if template is None:
            if node.subtree_id and node.subtree_id not in self.broken:
                hint = closest(node.subtree_id, self.templates) or (f"subtrees: {', '.join(sorted(self.templates))}" if self.templates else "define it under subtrees:")
                self.report.error(node.pos, f"unknown subtree '{node.subtree_id}'", hint)
            return None
        if template.id in stack:
            chain = " -> ".join([*stack[stack.index(template.id) :], template.id])
            self.report.error(node.pos, f"recursive subtree '{template.id}': {chain}", "a subtree cannot contain itself")
            return None
        name = node.name or str(uuid.uuid4())
        autoremap = bool(node.args.get("autoremap"))
        new_namespace = namespace if autoremap else get_absolute_reference(name, namespace)
        element = ET.Element("SubTree", {"ID": template.id, "name": name, **port_texts(node.ports)})
        template_element = ET.Element("BehaviorTree", {"ID": template.id}) if autoremap else self._template_element(template)
        try:
            new_table = build_subtree_remapping(element, {template.id: template_element}, table, namespace)
        except (ValueError, RuntimeError) as exc:
            self.report.error(node.pos, f"cannot wire the ports of subtree '{template.id}': {exc}")
            return None
        if autoremap:
            new_table = {**table, **new_table}
        for port, key in new_table.items():
            if CONST_PREFIX in key:
                where = node.port_pos.get(port) or template.port_pos.get(port, template.pos)
                self.const_origin.setdefault(key, where)
        entry = SubtreeEntry(template.id, name, new_namespace, dict(new_table))
        child_prefix = (prefix + "." if prefix else "") + name
        return self._expand(template.root, new_table, new_namespace, child_prefix, (*stack, template.id), (*entered, entry))


def _scalar_type(tp: Any) -> bool:
    return tp in (int, float, bool, str) or type_name(tp).startswith(("list[", "int", "float", "bool", "str"))
