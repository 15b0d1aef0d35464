"""Instantiate a validated tree: py_trees nodes from a :class:`~vinum_bt.tree.spec.TreeSpec`'s plan.

Everything was resolved when the tree was loaded; building only creates the nodes.
Composites and decorators get their parameters; leaves are created the way py_trees'
XML parser creates them -- ``cls(name=..., behaviour_class_name=<type>)`` then
``setup_ports(port_remappings, subtree_namespace)`` -- with the run's
:class:`~vinum_bt.runner.context.MissionContext` injected as ``context=`` into every
leaf whose constructor takes one (the ``functools.partial`` injection the XML parser
documents), so leaves never look up the robot themselves.
"""

from __future__ import annotations

import functools
import inspect
import operator
from collections.abc import Callable
from typing import Any

import py_trees
from py_trees.common import ParallelPolicy

from vinum_bt.errors import VinumError
from vinum_bt.runner.context import MissionContext
from vinum_bt.tree.spec import Catalogue, NodePlan, TreeSpec

__all__ = ["build_tree", "node_factories", "blackboard_condition"]

_OPS: dict[str, Callable[[Any, Any], bool]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
}


@functools.cache
def _takes_context(cls: type) -> bool:
    return "context" in inspect.signature(cls).parameters


def node_factories(catalogue: Catalogue, context: MissionContext) -> dict[str, Callable[..., Any]]:
    """``{type: class or partial(class, context=...)}``: the node registry py_trees' XML parser takes."""
    return {name: functools.partial(cls, context=context) if _takes_context(cls) else cls for name, cls in catalogue.items()}


def blackboard_condition(key: str, op: str, value: Any) -> Callable[[py_trees.blackboard.Client], bool]:
    """An eternal_guard condition: compare the blackboard value at ``key``; a missing key is False."""

    def condition(blackboard: py_trees.blackboard.Client) -> bool:
        if not blackboard.exists(key):
            return False
        if op == "exists":
            return True
        try:
            return bool(_OPS[op](blackboard.get(key), value))
        except TypeError:  # e.g. None < 1: an incomparable value does not satisfy the guard
            return False

    return condition


def _build(plan: NodePlan, factories: dict[str, Callable[..., Any]]) -> py_trees.behaviour.Behaviour:
    spec, kwargs = plan.spec, plan.kwargs
    if spec.kind == "leaf":
        try:
            node = factories[spec.type](name=plan.name, behaviour_class_name=spec.type)
            node.setup_ports(port_remappings=dict(plan.remappings), subtree_namespace=plan.namespace)
        except VinumError:
            raise
        except Exception as exc:  # a leaf's bug, before the robot moves: one positioned line, not a traceback
            raise VinumError(
                f"cannot build {spec.type} '{plan.name}': {type(exc).__name__}: {exc}", where=spec.pos, hint=f"a bug in the leaf's code, module {plan.cls.__module__}"
            ) from None
        return node
    children = [_build(child, factories) for child in plan.children]
    if spec.kind == "composite":
        if spec.type == "parallel":
            policy = ParallelPolicy.SuccessOnAll(synchronise=kwargs["synchronise"]) if kwargs["policy"] == "success_on_all" else ParallelPolicy.SuccessOnOne()
            return py_trees.composites.Parallel(name=plan.name, policy=policy, children=children)
        return plan.cls(name=plan.name, children=children, **kwargs)
    if spec.type == "eternal_guard":
        cond = kwargs["condition"]
        return py_trees.decorators.EternalGuard(
            name=plan.name,
            child=children[0],
            condition=blackboard_condition(cond["key"], cond["op"], cond["value"]),
            blackboard_keys={cond["key"]},
        )
    return plan.cls(name=plan.name, child=children[0], **kwargs)


def build_tree(spec: TreeSpec, context: MissionContext) -> py_trees.behaviour.Behaviour:
    """The py_trees root of ``spec``, with ``context`` injected into the mission leaves."""
    used = {plan.spec.type for plan in spec.plan.walk() if plan.spec.kind == "leaf"}
    factories = node_factories({k: v for k, v in spec.catalogue.items() if k in used}, context)
    return _build(spec.plan, factories)
