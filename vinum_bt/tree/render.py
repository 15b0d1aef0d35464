"""Show a loaded tree to people: a unicode outline (``vinum show``) and Graphviz dot (``--dot``).

Both draw the *expanded* tree -- what py_trees will actually run -- so every leaf
shows its ports with the absolute blackboard keys they resolve to (``→ /FirstStop/x``)
or the literal they hold (``= 0.5``), and every subtree instance shows where it was
entered and which namespace it opened.
"""

from __future__ import annotations

from py_trees.ports import CONST_PREFIX, PortsMixin, decode_const_value
from py_trees.ports_utils import strip_trailing_uuid4

from vinum_bt.tree.kinds import default_text
from vinum_bt.tree.spec import NodePlan, TreeSpec

__all__ = ["outline", "to_dot", "port_lines"]


def _label(plan: NodePlan) -> str:
    spec = plan.spec
    text = spec.type
    if spec.name:
        text += f' "{spec.name}"'
    args = []
    for key, value in plan.kwargs.items():
        if key == "condition":
            args.append(f"{value['key']} {value['op']}" + ("" if value["op"] == "exists" else f" {value['value']!r}"))
        else:
            args.append(f"{key}={getattr(value, 'name', value)}")
    return text + (f"  ({', '.join(args)})" if args else "")


def port_lines(plan: NodePlan) -> list[str]:
    """One line per port of a leaf: ``name → /key``, ``name = literal`` or ``name (default ...)``."""
    cls = plan.cls
    if not issubclass(cls, PortsMixin):  # composites and decorators have no ports
        return []
    lines = []
    for port, info in {**cls.input_ports(), **cls.output_ports()}.items():
        arrow = "←" if port in cls.output_ports() else "→"
        key = plan.remappings.get(port)
        if key is None:
            default = f"default {default_text(info.default_value)}" if info.has_default else "not wired"
            lines.append(f"{port} ({default})")
        elif CONST_PREFIX in key:
            lines.append(f"{port} = {decode_const_value(key)}")
        else:
            lines.append(f"{port} {arrow} {strip_trailing_uuid4(key)}")
    return lines


def _entered(plan: NodePlan) -> list[str]:
    return [f"⤷ subtree {e.id} as {e.name} (namespace {e.namespace})" for e in plan.entered]


def outline(spec: TreeSpec) -> str:
    """The expanded tree as an indented unicode outline with ports and remappings."""
    head = f"{spec.name} ({spec.source})" + (f"\n{spec.description}" if spec.description else "")
    lines = [head]

    def walk(plan: NodePlan, prefix: str, last: bool, top: bool) -> None:
        branch = "" if top else ("└── " if last else "├── ")
        inner = prefix + ("" if top else ("    " if last else "│   "))
        for entry in _entered(plan):
            lines.append(prefix + branch + entry)
            branch = "" if top else ("    " if last else "│   ")
        lines.append(prefix + branch + _label(plan))
        if plan.spec.kind == "leaf":
            lines.extend(inner + "    " + text for text in port_lines(plan))
        for i, child in enumerate(plan.children):
            walk(child, inner, i == len(plan.children) - 1, False)

    walk(spec.plan, "", True, True)
    return "\n".join(lines) + "\n"


def _dot_text(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def to_dot(spec: TreeSpec) -> str:
    """The expanded tree as a Graphviz digraph (leaves list their ports)."""
    lines = [f'digraph "{_dot_text(spec.name)}" {{', "  node [shape=box, fontname=Helvetica];"]
    ids: dict[int, str] = {}
    for plan in spec.plan.walk():
        ident = ids.setdefault(id(plan), f"n{len(ids)}")
        label = "\\n".join(_dot_text(t) for t in [*_entered(plan), _label(plan), *(port_lines(plan) if plan.spec.kind == "leaf" else [])])
        shape = "ellipse" if plan.spec.kind == "leaf" else "box"
        lines.append(f'  {ident} [label="{label}", shape={shape}];')
        for child in plan.children:
            lines.append(f"  {ident} -> {ids.setdefault(id(child), f'n{len(ids)}')};")
    lines.append("}")
    return "\n".join(lines) + "\n"
