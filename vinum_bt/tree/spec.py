"""The validated form of a tree file: what the loader produces and the builder consumes.

A tree file is read into three layers of plain dataclasses:

* :class:`NodeSpec` -- one node as written (type, name, fields, ports, children),
  with the position of everything in its file. Subtree templates keep their
  ``subtree`` reference nodes unexpanded, so exporters can write them back.
* :class:`Template` -- a named subtree (``subtrees:`` entry or imported one).
* :class:`NodePlan` -- one node of the *expanded* tree: subtree references replaced by
  their templates, every node with its final py_trees name, its blackboard namespace
  and, for leaves, the absolute blackboard key of every wired port, resolved with
  py_trees' XML parser rules. The builder only instantiates what the plan says.

:class:`TreeSpec` holds all of it plus the file's name, description, resolved params
and warnings.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from py_trees.ports import PortsMixin

from vinum_bt.errors import Diagnostic, Position

__all__ = ["Catalogue", "LeafClass", "NodeSpec", "Template", "NodePlan", "SubtreeEntry", "TreeSpec"]

LeafClass = type[PortsMixin]
"""A leaf type of the catalogue: a py_trees behaviour class with declared ports."""
Catalogue = dict[str, LeafClass]
"""Leaf types by the name a tree file uses."""


@dataclass
class NodeSpec:
    """One node as written in a tree file.

    ``kind`` is ``composite``, ``decorator``, ``leaf`` or ``subtree``; ``type`` the node
    type as written (``sequence``, ``retry``, ``NavigateTo``, ``subtree``). ``args`` are
    the composite/decorator parameters after conversion (``memory``, ``num_failures``
    ... a ``"{key}"`` string where a decorator parameter is wired to a subtree port;
    ``autoremap: True`` on a subtree instance that shares its parent's keys, BT.CPP's
    ``_autoremap``);
    ``ports`` the leaf's or subtree instance's port values as written (``"{key}"``
    strings or literals); ``subtree_id`` the template a ``subtree`` node instantiates.
    """

    kind: str
    type: str
    pos: Position
    name: str | None = None
    args: dict[str, Any] = field(default_factory=dict)
    ports: dict[str, Any] = field(default_factory=dict)
    port_pos: dict[str, Position] = field(default_factory=dict)
    arg_pos: dict[str, Position] = field(default_factory=dict)
    children: list[NodeSpec] = field(default_factory=list)
    subtree_id: str = ""

    def walk(self) -> Iterator[NodeSpec]:
        """This node and all nodes below it, depth first (subtree references not entered)."""
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class Template:
    """A named subtree: its default port values (remappings) and its root node."""

    id: str
    root: NodeSpec
    pos: Position
    ports: dict[str, Any] = field(default_factory=dict)
    port_pos: dict[str, Position] = field(default_factory=dict)


@dataclass(frozen=True)
class SubtreeEntry:
    """Where the expanded tree entered a subtree instance (shown by ``vinum show``)."""

    id: str
    name: str
    namespace: str
    remappings: dict[str, str]


@dataclass
class NodePlan:
    """One node of the expanded tree, ready to instantiate.

    ``name`` is the py_trees node name (parent-prefixed, as the XML parser makes it),
    ``namespace`` the subtree namespace its ports live in, ``remappings`` the absolute
    blackboard key of each wired port (``__const_`` keys carry literals), ``kwargs`` the
    constructor parameters of composites and decorators, ``entered`` the subtree
    instances whose root this node is (outermost first).
    """

    spec: NodeSpec
    name: str
    namespace: str
    cls: type
    kwargs: dict[str, Any] = field(default_factory=dict)
    remappings: dict[str, str] = field(default_factory=dict)
    children: list[NodePlan] = field(default_factory=list)
    entered: tuple[SubtreeEntry, ...] = ()

    def walk(self) -> Iterator[NodePlan]:
        """This node and all nodes below it, depth first."""
        yield self
        for child in self.children:
            yield from child.walk()


@dataclass
class TreeSpec:
    """A loaded, fully validated tree file."""

    name: str
    description: str
    source: str
    params: dict[str, Any]
    defaults: dict[str, str]  # `defaults:` of the file: the scenario and profile `vinum run` uses unless told
    root: NodeSpec
    plan: NodePlan
    subtrees: dict[str, Template] = field(default_factory=dict)
    catalogue: Catalogue = field(default_factory=dict, repr=False)
    warnings: list[Diagnostic] = field(default_factory=list)
    files: list[str] = field(default_factory=list)  # every file read: the main file, then its imports

    def node_count(self) -> int:
        """How many py_trees nodes the built tree will have."""
        return sum(1 for _ in self.plan.walk())
