"""The tree language: YAML (or XML: BT.CPP v4 or py_trees') tree files -> validated specs -> py_trees trees.

    spec = load_tree("trees/demo.yaml", params={"wait": 0.5})   # every error, positioned
    root = build_tree(spec, context)                          # py_trees nodes, context injected

:func:`load_tree` reads and validates (:mod:`~vinum_bt.tree.loader`), resolving names
and blackboard keys exactly as ``py_trees.parsers.behaviour_tree_xml`` would
(:mod:`~vinum_bt.tree.wiring`); :func:`build_tree` instantiates
(:mod:`~vinum_bt.tree.builder`); :func:`to_xml` (dialect ``btcpp`` or ``py_trees``) /
:func:`to_yaml` export (:mod:`~vinum_bt.tree.export`, :mod:`~vinum_bt.tree.btcpp`);
:func:`parse_set` reads ``--set name=value`` options.
The leaf types come from the behaviour catalogue (:mod:`~vinum_bt.tree.registry`).
"""

from vinum_bt.tree.builder import build_tree
from vinum_bt.tree.export import to_xml, to_yaml
from vinum_bt.tree.loader import load_tree
from vinum_bt.tree.params import parse_set
from vinum_bt.tree.spec import NodePlan, NodeSpec, Template, TreeSpec

__all__ = ["load_tree", "build_tree", "parse_set", "to_xml", "to_yaml", "TreeSpec", "NodeSpec", "NodePlan", "Template"]
