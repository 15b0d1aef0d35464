"""Run a tree in the real BehaviorTree.CPP (``behaviortreepy``) and in vinum with stub leaves (no tests here).

``behaviortreepy`` registers Python leaves without ports, and BT.CPP refuses a port
its node type does not declare. So each leaf element ``<Type name=N ports...>`` is
handed to BT.CPP as ``<SubTree ID="TypeLeaf" name=N ports...>`` around one stub
action, with ``TypeLeaf``'s ports (and their defaults) declared in
``<TreeNodesModel>`` -- exactly the leaf's own port model -- so BT.CPP itself
resolves every port: ``{key}`` remaps through its subtree blackboards, literals and
defaults are set by BT.CPP. Everything else of the file (controls, decorators,
subtrees, ``_autoremap``, subtree models) is what BT.CPP loads unchanged.

A stub reads each of its ports and writes back what it read plus ``|`` and its own
access id, so a later access of the same blackboard entry sees every earlier one:
that is how the entries BT.CPP resolved are recovered (:func:`btcpp_entries`) and
compared with the absolute keys of vinum's plan (:func:`vinum_ports`). A stub's
status comes from a deterministic schedule shared by both runners, so the order of
leaf ticks can be compared too (:attr:`Run.trace`, :func:`vinum_trace`).
"""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
import zlib
from collections.abc import Iterator
from typing import Any

import behaviortreepy as bt
import py_trees
from py_trees.common import Status
from py_trees.ports import CONST_PREFIX, BehaviourWithPorts, decode_const_value

from vinum_bt.tree import build_tree
from vinum_bt.tree.kinds import default_text
from vinum_bt.tree.spec import NodePlan, TreeSpec

BUILTIN = {"Succeed": Status.SUCCESS, "Fail": Status.FAILURE}  # BT.CPP's AlwaysSuccess / AlwaysFailure
CALL_BUDGET = 200  # stub calls per run; after that every stub fails, so infinite repeats end

PortModel = dict[str, tuple[dict[str, str | None], list[str]]]  # type -> ({input: default text}, [outputs])


def catalogue_model(catalogue: dict[str, type], types: set[str]) -> PortModel:
    """The port model of leaf ``types`` as the behaviour classes declare it."""
    model: PortModel = {}
    for name in sorted(types):
        cls = catalogue[name]
        inputs = {p: (default_text(i.default_value) if i.has_default else None) for p, i in cls.input_ports().items()}
        model[name] = (inputs, list(cls.output_ports()))
    return model


def xml_model(xml_text: str) -> PortModel:
    """The port model of the ``<Action>`` entries of an XML file's ``<TreeNodesModel>``."""
    model: PortModel = {}
    for action in ET.fromstring(xml_text).iter("Action"):
        inputs = {p.get("name"): p.get("default") for p in action.findall("input_port")}
        model[action.get("ID")] = (inputs, [p.get("name") for p in action.findall("output_port")])
    return model


def wrap_leaves(xml_text: str, model: PortModel) -> str:
    """``xml_text`` with each modelled leaf as a SubTree around its stub, declared in TreeNodesModel."""
    root = ET.fromstring(xml_text)
    for element in root.iter():
        if element.tag in model:
            attrs = dict(element.attrib)
            element.attrib.clear()
            element.attrib.update({"ID": f"{element.tag}Leaf", **attrs})
            element.tag = "SubTree"
    nodes_model = root.find("TreeNodesModel")
    if nodes_model is None:
        nodes_model = ET.SubElement(root, "TreeNodesModel")
    for leaf_type, (inputs, _outputs) in model.items():
        wrapper = ET.SubElement(root, "BehaviorTree", {"ID": f"{leaf_type}Leaf"})
        ET.SubElement(wrapper, f"{leaf_type}Stub")
        declared = ET.SubElement(nodes_model, "SubTree", {"ID": f"{leaf_type}Leaf"})
        for port, default in inputs.items():
            if default:  # a port without one (BT.CPP: an empty default is none) stays undeclared: its own key
                ET.SubElement(declared, "input_port", {"name": port, "default": default})
    return ET.tostring(root, encoding="unicode")


@dataclasses.dataclass(frozen=True)
class Schedule:
    """Which stub calls succeed: all but the leaf ``failing`` and any leaf past ``cap`` calls, or a random mix."""

    failing: str = ""
    cap: int = CALL_BUDGET
    seed: int = 0

    def succeeds(self, leaf: str, call: int, total: int) -> bool:
        if total >= CALL_BUDGET:
            return False
        if self.seed:
            return zlib.crc32(f"{self.seed}:{leaf}:{call}".encode()) % (2 + self.seed % 4) != 0
        return leaf != self.failing and call < self.cap


def schedules(leaves: list[str], seeds: int = 10) -> list[Schedule]:
    """Each leaf failing alone, with and without every leaf failing from its third (or fourth) call on
    (so every fallback branch and every loop's end is reached: a fallback behind two others, whose
    leaves a repeat calls three times, too), and ``seeds`` pseudo-random mixes."""
    return [
        *(Schedule(failing=leaf, cap=cap) for cap in (CALL_BUDGET, 2, 3) for leaf in ["", *leaves]),
        *(Schedule(seed=s) for s in range(1, seeds + 1)),
    ]


@dataclasses.dataclass
class Run:
    """What the stubs saw in one run: the trace of (leaf, succeeded) and each access's observed value."""

    schedule: Schedule
    trace: list[tuple[str, bool]] = dataclasses.field(default_factory=list)
    seen: list[tuple[str, str, str | None]] = dataclasses.field(default_factory=list)  # (leaf, port, value)
    calls: dict[str, int] = dataclasses.field(default_factory=dict)

    def next_outcome(self, leaf: str) -> bool:
        call = self.calls.get(leaf, 0)
        self.calls[leaf] = call + 1
        ok = self.schedule.succeeds(leaf, call, len(self.trace))
        self.trace.append((leaf, ok))
        return ok


def _read(blackboard: Any, key: str) -> str | None:
    for getter in (blackboard.get_string, blackboard.get_double, blackboard.get_int, blackboard.get_bool):
        try:
            value = getter(key)
        except Exception:  # noqa: BLE001 - missing key, or an entry of another type
            continue
        return value if isinstance(value, str) else default_text(value)
    return None


def _leaf_path(full_path: str) -> str:
    """A stub's path without the stub itself: the wrapper SubTree's, i.e. the leaf's."""
    return full_path.rsplit("/", 1)[0]


def btcpp_runs(xml_text: str, model: PortModel, plans: list[Schedule]) -> list[Run]:
    """Load ``xml_text`` (leaves wrapped) in BT.CPP and tick it to the end once per schedule."""
    factory = bt.BehaviorTreeFactory()
    holder: dict[str, Run] = {}

    def stub(ports: list[str]):
        def tick(node: Any) -> Any:
            run, leaf = holder["run"], _leaf_path(node.full_path())
            blackboard = node.config().blackboard
            for port in ports:
                value = _read(blackboard, port)
                run.seen.append((leaf, port, value))
                try:
                    blackboard.set_string(port, f"{value or ''}|{leaf}#{port}")
                except Exception:  # noqa: BLE001 - BT.CPP 4.10 keeps numeric literals typed: a literal, not an entry
                    pass
            return bt.NodeStatus.SUCCESS if run.next_outcome(leaf) else bt.NodeStatus.FAILURE

        return tick

    for leaf_type, (inputs, outputs) in model.items():
        factory.register_simple_action(f"{leaf_type}Stub", stub([*inputs, *outputs]))
    wrapped = wrap_leaves(xml_text, model)
    factory.register_behavior_tree_from_text(wrapped)
    main = ET.fromstring(xml_text).get("main_tree_to_execute")
    runs = []
    for schedule in plans:
        holder["run"] = Run(schedule)
        tree = factory.create_tree(main)
        tree.tick_while_running(1)
        runs.append(holder["run"])
    return runs


def btcpp_entries(runs: list[Run]) -> tuple[dict[tuple[str, str], tuple[str, str]], dict[tuple[str, str], str]]:
    """From the stubs' observations: each access's entry (a union-find root) and its initial value."""
    parent: dict[tuple[str, str], tuple[str, str]] = {}

    def find(a: tuple[str, str]) -> tuple[str, str]:
        parent.setdefault(a, a)
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    initial: dict[tuple[str, str], str] = {}
    for run in runs:
        for leaf, port, value in run.seen:
            access = (leaf, port)
            find(access)
            if value is None:
                continue
            head, *earlier = value.split("|")
            if head:
                initial[access] = head
            if earlier:
                prior_leaf, prior_port = earlier[-1].rsplit("#", 1)
                parent[find(access)] = find((prior_leaf, prior_port))
    return {a: find(a) for a in parent}, initial


def _leaves(plan: NodePlan, chain: tuple[str, ...] = ()) -> Iterator[tuple[str, NodePlan]]:
    chain = (*chain, *(e.name for e in plan.entered))
    if plan.spec.kind == "leaf":
        yield "/".join((*chain, plan.spec.name or plan.spec.type)), plan
    for child in plan.children:
        yield from _leaves(child, chain)


def vinum_leaves(spec: TreeSpec) -> dict[str, NodePlan]:
    """Every leaf of the plan by its BT.CPP path (subtree instance names / leaf name)."""
    found: dict[str, NodePlan] = {}
    for path, plan in _leaves(spec.plan):
        assert path not in found, f"two leaves at the BT.CPP path {path}: name them"
        found[path] = plan
    return found


def vinum_ports(spec: TreeSpec) -> dict[tuple[str, str], tuple[str, str]]:
    """Each leaf port of the plan: ``("key", absolute key)``, ``("literal", text)`` or ``("default", text)``."""
    ports: dict[tuple[str, str], tuple[str, str]] = {}
    for path, plan in vinum_leaves(spec).items():
        if plan.spec.type in BUILTIN:
            continue
        cls = plan.cls
        for port, info in cls.input_ports().items():
            key = plan.remappings.get(port)
            if key is None:
                if info.has_default:
                    ports[(path, port)] = ("default", default_text(info.default_value))
            elif CONST_PREFIX in key:
                ports[(path, port)] = ("literal", decode_const_value(key))
            else:
                ports[(path, port)] = ("key", key)
        for port in cls.output_ports():
            if port in plan.remappings:
                ports[(path, port)] = ("key", plan.remappings[port])
    return ports


def same_text(a: str, b: str) -> bool:
    """Literal texts equal, numbers compared as numbers (BT.CPP may hold 0.5 as 0.500000)."""
    try:
        return float(a) == float(b)
    except ValueError:
        return a == b


def vinum_trace(spec: TreeSpec, schedule: Schedule, max_ticks: int = 2000) -> list[tuple[str, bool]]:
    """Tick vinum's tree of ``spec`` with stub leaves on the same schedule; the (leaf, succeeded) trace."""
    paths = {plan.name: path for path, plan in vinum_leaves(spec).items()}
    run = Run(schedule)

    def stub_class(cls: type) -> type:
        fixed = BUILTIN.get(cls.__name__)

        def update(self: BehaviourWithPorts) -> Status:
            if fixed is not None:
                return fixed
            return Status.SUCCESS if run.next_outcome(paths[self.name]) else Status.FAILURE

        return type(f"{cls.__name__}Stub", (BehaviourWithPorts,), {"INPUT_PORTS": cls.INPUT_PORTS, "OUTPUT_PORTS": cls.OUTPUT_PORTS, "update": update})

    py_trees.blackboard.Blackboard.clear()
    stubs = {name: stub_class(cls) for name, cls in spec.catalogue.items()}
    root = build_tree(dataclasses.replace(spec, catalogue=stubs), context=None)  # type: ignore[arg-type]
    for _ in range(max_ticks):
        root.tick_once()
        if root.status != Status.RUNNING:
            break
    return run.trace
