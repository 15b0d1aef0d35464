"""The BT.CPP v4 XML dialect: which BT.CPP node each vinum node is, and the writer.

BT.CPP v4 (and Groot2, which edits BT.CPP files) has its own standard node library
with its own names, ports and semantics. This module holds the one table between
it and the tree language, used both ways: :func:`to_btcpp_xml` writes a loaded tree
with it, and :mod:`~vinum_bt.tree.xmlread` reads BT.CPP files with it.

==============================  ========================================================
vinum (py_trees)                BT.CPP v4
==============================  ========================================================
``sequence`` memory true        ``Sequence`` (resumes at a RUNNING child, restarts after a failure)
``sequence`` memory false       ``ReactiveSequence``
``sequence_with_memory``        ``SequenceWithMemory`` (retries the failed child, no restart)
``selector`` memory true        ``Fallback``
``selector`` memory false       ``ReactiveFallback``
``parallel`` success_on_all     ``Parallel success_count="-1" failure_count="1"``
``parallel`` success_on_one     ``Parallel success_count="1" failure_count="1"``
``retry`` num_failures N        ``RetryUntilSuccessful num_attempts="N"``
``repeat`` num_success N        ``Repeat num_cycles="N"`` (-1: forever in both)
``timeout`` duration s          ``Timeout msec="1000 s"``
``delay`` duration s            ``Delay delay_msec="1000 s"``
``inverter``                    ``Inverter``
``failure_is_success``          ``ForceSuccess``
``success_is_failure``          ``ForceFailure``
``success_is_running``          ``KeepRunningUntilFailure``
``oneshot`` on_completion       ``RunOnce then_skip="false"``
leaf ``Succeed`` / ``Fail``     ``AlwaysSuccess`` / ``AlwaysFailure``
``subtree`` (ports)             ``SubTree`` (remaps); ``autoremap: true`` is ``_autoremap="true"``
template ``ports``              ``<TreeNodesModel><SubTree>`` ports with ``default``
==============================  ========================================================

Everything else (``eternal_guard`` and the other py_trees decorators, a parallel with
``synchronise: false``, BT.CPP's scripts and pre/post conditions, ``Switch``,
``IfThenElse`` ...) has no node with the same meaning on the other side and is a
positioned error, never an approximation. docs/tree-format.md discusses where the
timing of the mapped nodes differs (a parallel's early return; BT.CPP repeats a child
within one tick, py_trees across ticks); vinum's ``retry`` re-ticks a failed child within
the tick as BT.CPP's does (:mod:`~vinum_bt.tree.btcpp_nodes`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from py_trees.common import OneShotPolicy

from vinum_bt.errors import Diagnostic, VinumError
from vinum_bt.tree.kinds import default_text, type_name
from vinum_bt.tree.nodes import key_name
from vinum_bt.tree.spec import NodeSpec, TreeSpec
from vinum_bt.tree.wiring import port_texts

__all__ = [
    "to_btcpp_xml",
    "CONTROLS",
    "DECORATOR_PORTS",
    "DECORATOR_TYPES",
    "BUILTIN_LEAVES",
    "UNSUPPORTED",
    "SCRIPT_ATTRIBUTES",
]

# BT.CPP control tag -> (vinum composite type, its fixed vinum parameters).
CONTROLS: dict[str, tuple[str, dict[str, Any]]] = {
    "Sequence": ("sequence", {"memory": True}),
    "ReactiveSequence": ("sequence", {"memory": False}),
    "SequenceWithMemory": ("sequence_with_memory", {}),
    "Fallback": ("selector", {"memory": True}),
    "ReactiveFallback": ("selector", {"memory": False}),
    "Parallel": ("parallel", {}),
}
# BT.CPP decorator tag -> vinum decorator type; DECORATOR_PORTS: its BT.CPP port ->
# (vinum parameter, how many BT.CPP units make one vinum unit).
DECORATOR_TYPES: dict[str, str] = {
    "Inverter": "inverter",
    "ForceSuccess": "failure_is_success",
    "ForceFailure": "success_is_failure",
    "KeepRunningUntilFailure": "success_is_running",
    "RetryUntilSuccessful": "retry",
    "Repeat": "repeat",
    "Timeout": "timeout",
    "Delay": "delay",
    "RunOnce": "oneshot",
}
DECORATOR_PORTS: dict[str, dict[str, tuple[str, int]]] = {
    "RetryUntilSuccessful": {"num_attempts": ("num_failures", 1)},
    "Repeat": {"num_cycles": ("num_success", 1)},
    "Timeout": {"msec": ("duration", 1000)},
    "Delay": {"delay_msec": ("duration", 1000)},
}
# BT.CPP leaves of the standard library -> the vinum leaf with the same behaviour.
BUILTIN_LEAVES: dict[str, str] = {"AlwaysSuccess": "Succeed", "AlwaysFailure": "Fail"}
# BT.CPP standard nodes vinum cannot give the same meaning, and why.
_SCRIPT = "it runs a script, and a tree file never holds code"
UNSUPPORTED: dict[str, str] = {
    "Script": _SCRIPT,
    "ScriptCondition": _SCRIPT,
    "Precondition": _SCRIPT,
    "SetBlackboard": "vinum writes the blackboard only through leaf output ports (e.g. SetValue)",
    "UnsetBlackboard": "vinum writes the blackboard only through leaf output ports",
    "IfThenElse": "py_trees has no if-then-else composite",
    "WhileDoElse": "py_trees has no while-do-else composite",
    "TryCatch": "py_trees has no try-catch composite",
    "ParallelAll": "py_trees' parallel fails on the first failing child; it has no max_failures threshold",
    "Sleep": "vinum's mission-clock wait is the Wait leaf",
    "SubTreePlus": "BT.CPP v4 replaced it by SubTree with _autoremap",
    "ManualSelector": "it needs a terminal",
    "SkipUnlessUpdated": "py_trees has no SKIPPED status",
    "WaitValueUpdate": "vinum has no blackboard-update watch",
    "AlwaysRunning": "write the Running leaf",
    **{f"Switch{n}": "py_trees has no switch composite" for n in range(2, 7)},
    **{f"Loop{t}": "py_trees has no queue loop" for t in ("Int", "Double", "Bool", "String")},
}
# BT.CPP pre/post-condition attributes: scripts, which vinum never runs.
SCRIPT_ATTRIBUTES = ("_skipIf", "_failureIf", "_successIf", "_while", "_onSuccess", "_onFailure", "_onHalted", "_post")

_LEAF_TAGS = {vinum: tag for tag, vinum in BUILTIN_LEAVES.items()}
_MS_HINT = "BT.CPP times are whole milliseconds"


class _Writer:
    def __init__(self, spec: TreeSpec) -> None:
        self.spec = spec
        self.problems: list[Diagnostic] = []

    def fail(self, node: NodeSpec, message: str, hint: str = "") -> None:
        self.problems.append(Diagnostic(node.pos, message, hint or "keep it in YAML, or write `--dialect py_trees`"))

    def node(self, node: NodeSpec, parent: ET.Element) -> None:
        attrs = {"name": node.name} if node.name else {}
        if node.kind == "subtree":
            remap = {"_autoremap": "true"} if node.args.get("autoremap") else {}
            ET.SubElement(parent, "SubTree", {"ID": node.subtree_id, **attrs, **remap, **port_texts(node.ports)})
            return
        if node.kind == "leaf":
            builtin = _LEAF_TAGS.get(node.type)
            if builtin and not node.ports:
                ET.SubElement(parent, builtin, attrs)
            else:
                ET.SubElement(parent, node.type, {**attrs, **port_texts(node.ports)})
            return
        found = self.composite(node) if node.kind == "composite" else self.decorator(node)
        if found is None:
            return
        tag, params = found
        element = ET.SubElement(parent, tag, {**attrs, **params})
        for child in node.children:
            self.node(child, element)

    def composite(self, node: NodeSpec) -> tuple[str, dict[str, str]] | None:
        wired = [p for p, v in node.args.items() if isinstance(v, str) and key_name(v)]
        if wired:
            self.fail(node, f"{node.type}'s '{wired[0]}' is wired to a subtree port; BT.CPP fixes it in the XML", "give it a literal")
            return None
        if node.type == "sequence_with_memory":
            return "SequenceWithMemory", {}
        if node.type == "parallel":
            policy, synchronise = node.args.get("policy", "success_on_one"), node.args.get("synchronise", True)
            if policy == "success_on_all" and not synchronise:
                self.fail(node, "a parallel with `synchronise: false` re-ticks children that already succeeded; BT.CPP's Parallel never does", "drop `synchronise: false`")
                return None
            return "Parallel", {"success_count": "-1" if policy == "success_on_all" else "1", "failure_count": "1"}
        memory = node.args.get("memory", True)
        if node.type == "sequence":
            return ("Sequence" if memory else "ReactiveSequence"), {}
        return ("Fallback" if memory else "ReactiveFallback"), {}

    def decorator(self, node: NodeSpec) -> tuple[str, dict[str, str]] | None:
        tags = {vinum: tag for tag, vinum in DECORATOR_TYPES.items()}
        tag = tags.get(node.type)
        if tag is None:
            hint = "BT.CPP guards are scripts (_while, _failureIf), which vinum does not write" if node.type == "eternal_guard" else ""
            self.fail(node, f"decorator '{node.type}' has no BT.CPP v4 node with the same meaning", hint)
            return None
        if tag == "RunOnce":
            if node.args.get("policy") is not OneShotPolicy.ON_COMPLETION:
                self.fail(node, "oneshot with policy on_successful_completion has no BT.CPP v4 node (RunOnce latches failures too)")
                return None
            return tag, {"then_skip": "false"}
        params: dict[str, str] = {}
        for port, (pname, scale) in DECORATOR_PORTS.get(tag, {}).items():
            value = node.args[pname]
            if isinstance(value, str) and key_name(value):
                if scale != 1:
                    self.fail(node, f"{node.type}'s '{pname}' (seconds) is wired to {value}; BT.CPP's {tag} takes {port} in milliseconds, so it must be a literal", _MS_HINT)
                    return None
                params[port] = value
                continue
            scaled = value * scale
            if scale != 1 and (scaled < 0 or abs(scaled - round(scaled)) > 1e-6):
                self.fail(node, f"{node.type}'s {pname}={value} is not a whole number of milliseconds", _MS_HINT)
                return None
            if scale == 1 and not (value >= 1 or value == -1 and tag == "Repeat"):
                self.fail(node, f"{node.type} with {pname}={value} does not mean the same in BT.CPP's {tag}", "BT.CPP counts attempts and cycles from 1 (-1: repeat forever)")
                return None
            params[port] = str(int(round(scaled)))
        return tag, params


def port_model(parent: ET.Element, direction: str, ports: dict[str, Any]) -> None:
    """Declare ``ports`` under ``parent`` as TreeNodesModel ``input_port``/``output_port`` elements."""
    for port, info in ports.items():
        attrs = {"name": port, "type": type_name(info.data_type)}
        if info.has_default:
            attrs["default"] = default_text(info.default_value)
        ET.SubElement(parent, f"{direction}_port", attrs).text = info.description or None


def _nodes_model(spec: TreeSpec, root: ET.Element) -> None:
    model = ET.SubElement(root, "TreeNodesModel")
    tops = [spec.root, *(t.root for t in spec.subtrees.values())]
    leaves = {n.type for top in tops for n in top.walk() if n.kind == "leaf" and not (n.type in _LEAF_TAGS and not n.ports)}
    for node_type in sorted(leaves):
        cls = spec.catalogue[node_type]
        element = ET.SubElement(model, "Action", {"ID": node_type})
        port_model(element, "input", cls.input_ports())
        port_model(element, "output", cls.output_ports())
    for template in spec.subtrees.values():
        if not template.ports:
            continue
        element = ET.SubElement(model, "SubTree", {"ID": template.id})
        for port, text in port_texts(template.ports).items():
            direction = "inout" if key_name(text) else "input"
            ET.SubElement(element, f"{direction}_port", {"name": port, "default": text})


def to_btcpp_xml(spec: TreeSpec) -> str:
    """The tree as BT.CPP v4 XML (text); every node without a BT.CPP equivalent is a positioned error."""
    writer = _Writer(spec)
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": spec.name})
    writer.node(spec.root, ET.SubElement(root, "BehaviorTree", {"ID": spec.name}))
    for template in spec.subtrees.values():
        writer.node(template.root, ET.SubElement(root, "BehaviorTree", {"ID": template.id}))
    if writer.problems:
        raise VinumError(writer.problems)
    _nodes_model(spec, root)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
