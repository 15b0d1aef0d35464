"""The tree commands of ``vinum``: validate, show, convert, behaviours, schema.

    vinum validate TREE [--set k=v ...] [--config F] [--behaviours DIR]   # OK + warnings, or errors (exit 2)
    vinum show TREE [--dot FILE]           # the expanded tree with ports and blackboard keys
    vinum convert IN OUT [--dialect D]     # YAML <-> XML by file extension; D: btcpp (default) or py_trees
    vinum behaviours [--json]              # the leaf catalogue with ports
    vinum schema [-o FILE]                 # JSON Schema of the tree format

``TREE`` is a path or the name of a built-in tree (``vinum validate demo``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from vinum_bt.errors import Position, VinumError
from vinum_bt.tree import load_tree, parse_set, to_xml, to_yaml
from vinum_bt.tree.export import DIALECTS
from vinum_bt.tree.kinds import default_text, type_name
from vinum_bt.tree.registry import catalogue, first_doc_line
from vinum_bt.tree.render import outline, to_dot
from vinum_bt.tree.schema import tree_schema
from vinum_bt.tree.spec import TreeSpec

__all__ = ["register", "add_tree_arguments", "load_from_args", "catalogue_entries"]


def add_tree_arguments(parser: argparse.ArgumentParser) -> None:
    """The TREE argument and the options that choose what it loads with."""
    parser.add_argument("tree", metavar="TREE", help="a tree file (.yaml or .xml) or a built-in tree name")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE", help="override a tree param (repeatable); the value is read as YAML")
    parser.add_argument("--config", metavar="FILE", help="a YAML file of param values")
    parser.add_argument(
        "--behaviours", dest="behaviour_dirs", action="append", default=[], metavar="DIR", help="also load PortsMixin behaviours from the .py files in DIR (repeatable)"
    )


def load_from_args(args: argparse.Namespace) -> TreeSpec:
    """Load the tree the parsed arguments name (see :func:`add_tree_arguments`)."""
    return load_tree(
        args.tree,
        params=parse_set(args.sets),
        config=args.config,
        behaviour_dirs=[Path(d) for d in args.behaviour_dirs],
    )


def _print_warnings(spec: TreeSpec) -> None:
    for warning in spec.warnings:
        print(warning.format(), file=sys.stderr)


def _validate(args: argparse.Namespace) -> int:
    spec = load_from_args(args)
    _print_warnings(spec)
    noun = "warning" if len(spec.warnings) == 1 else "warnings"
    print(f"OK {spec.source}: tree '{spec.name}', {spec.node_count()} nodes, {len(spec.warnings)} {noun}")
    return 0


def _show(args: argparse.Namespace) -> int:
    spec = load_from_args(args)
    _print_warnings(spec)
    sys.stdout.write(outline(spec))
    if args.dot:
        Path(args.dot).write_text(to_dot(spec), encoding="utf-8")
        print(f"wrote {args.dot}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in (".xml", ".yaml", ".yml"):
        raise VinumError(f"cannot tell the format of {out}", where=Position(str(out)), hint="name the output .xml (BT.CPP v4, or --dialect py_trees) or .yaml")
    if args.dialect and suffix != ".xml":
        raise VinumError(f"--dialect is for XML output, not {out.name}", where=Position("--dialect"), hint="name the output .xml, or drop --dialect")
    spec = load_from_args(args)
    _print_warnings(spec)
    dialect = args.dialect or "btcpp"
    text = to_xml(spec, dialect) if suffix == ".xml" else to_yaml(spec)
    out.write_text(text, encoding="utf-8")
    what = f", {dialect} dialect" if suffix == ".xml" else ""
    print(f"wrote {out} ({spec.node_count()} nodes{what})")
    return 0


def _port_entry(info: Any) -> dict[str, Any]:
    default = default_text(info.default_value) if info.has_default else None
    return {"type": type_name(info.data_type), "required": bool(info.required and not info.has_default), "default": default, "description": info.description}


def catalogue_entries(behaviour_dirs: list[Path] | tuple[Path, ...] = ()) -> list[dict[str, Any]]:
    """The catalogue as JSON-able records: type, module, summary, inputs, outputs."""
    return [
        {
            "type": name,
            "module": cls.__module__,
            "summary": first_doc_line(cls),
            "inputs": {p: _port_entry(i) for p, i in cls.input_ports().items()},
            "outputs": {p: _port_entry(i) for p, i in cls.output_ports().items()},
        }
        for name, cls in sorted(catalogue(behaviour_dirs).items())
    ]


def _behaviours(args: argparse.Namespace) -> int:
    entries = catalogue_entries([Path(d) for d in args.behaviour_dirs])
    if args.json:
        print(json.dumps(entries, indent=2))
        return 0
    for entry in entries:
        print(f"{entry['type']}  ({entry['module']})")
        if entry["summary"]:
            print(f"    {entry['summary']}")
        for direction, arrow in (("inputs", "in "), ("outputs", "out")):
            for port, info in entry[direction].items():
                flags = "required" if info["required"] else (f"default {info['default']!r}" if info["default"] is not None else "optional")
                text = f"      {arrow} {port}: {info['type']} [{flags}]"
                print(text + (f"  {info['description']}" if info["description"] else ""))
    return 0


def _schema(args: argparse.Namespace) -> int:
    text = json.dumps(tree_schema(catalogue([Path(d) for d in args.behaviour_dirs])), indent=2) + "\n"
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}")
    else:
        sys.stdout.write(text)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add validate, show, convert, behaviours and schema to ``vinum``."""
    validate = subparsers.add_parser(
        "validate",
        help="check a tree file; print OK and warnings, or every error",
        description="Load TREE as `vinum run` would (imports, params, --set, --config, every port and type) "
        "without running it. Prints OK and any warnings, or every problem as FILE:LINE:COL: error: ... "
        "and exits 2. Example: vinum validate trees/my_row.yaml --set autonomy=supervised",
    )
    add_tree_arguments(validate)
    validate.set_defaults(func=_validate)

    show = subparsers.add_parser(
        "show",
        help="print the expanded tree with its ports and blackboard keys",
        description="Print TREE as it will run: subtrees expanded, params substituted, each leaf with its ports "
        "and the blackboard key (or literal value) each one reads or writes. --dot FILE also writes "
        "it for Graphviz (dot -Tpng FILE -o tree.png). Example: vinum show vineyard_row",
    )
    add_tree_arguments(show)
    show.add_argument("--dot", metavar="FILE", help="also write the tree as a Graphviz dot file")
    show.set_defaults(func=_show)

    convert = subparsers.add_parser(
        "convert",
        help="convert a tree between YAML and XML (BT.CPP v4 or py_trees)",
        description="Write TREE to OUT in the format OUT's extension names: .yaml (vinum's format) or .xml "
        "(BehaviorTree.CPP v4 by default, loadable by BT.CPP 4.x; --dialect py_trees for py_trees' "
        "XML parser). The tree is validated first. Example: vinum convert vineyard_row row.xml",
    )
    add_tree_arguments(convert)
    convert.add_argument("output", metavar="OUT", help="the file to write: .xml or .yaml")
    convert.add_argument(
        "--dialect", choices=DIALECTS, default=None, help="XML dialect: btcpp (BehaviorTree.CPP v4, the default) or py_trees (py_trees.parsers.behaviour_tree_xml)"
    )
    convert.set_defaults(func=_convert)

    behaviours = subparsers.add_parser("behaviours", help="list the leaf types a tree may use, with their ports")
    behaviours.add_argument("--json", action="store_true", help="print JSON for tools")
    behaviours.add_argument("--behaviours", dest="behaviour_dirs", action="append", default=[], metavar="DIR", help="also load behaviours from the .py files in DIR")
    behaviours.set_defaults(func=_behaviours)

    schema = subparsers.add_parser("schema", help="write the JSON Schema of the tree format (for editors)")
    schema.add_argument("-o", "--output", metavar="FILE", help="write to FILE instead of stdout")
    schema.add_argument("--behaviours", dest="behaviour_dirs", action="append", default=[], metavar="DIR", help="also include behaviours from the .py files in DIR")
    schema.set_defaults(func=_schema)
