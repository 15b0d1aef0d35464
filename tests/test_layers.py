"""The layers of ARCHITECTURE.md, checked on the import statements of every module.

Walks the AST of every module of ``vinum_bt/`` and ``behaviours/`` (lazy imports inside
functions included) and fails on an import the layers forbid. There are no known
exceptions left (issue 13, item 4; issue 16: the Foxglove view and the MCAP recorder
share robot/trial_topics.py): every forbidden import fails.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

# (who, may not import, why) -- module names as regular expressions
RULES = [
    (
        r"vinum_bt\.(geometry|perception)\b",
        r"(py_trees|rclpy|pybullet|behaviours|vinum_bt\.(robot|runner|mission|viz|tree|cli|bench|sweep))\b",
        "geometry and perception are pure: numpy, OpenCV, torch only",
    ),
    (
        r"behaviours\b",
        r"vinum_bt\.(robot\.(sim|ros2|replay)|mission|viz|cli|sweep|bench|tree)\b",
        "leaves reach the robot through context.robot and services through context.services",
    ),
    (
        r"vinum_bt\.robot\b",
        r"(py_trees|behaviours|vinum_bt\.(runner|mission|viz|tree|cli|geometry|perception|bench|sweep))\b",
        "the robot port and its adapters sit below the runner and the pure layers",
    ),
    (r"vinum_bt\.mission\b", r"(behaviours|vinum_bt\.(viz|cli|tree))\b", "mission services sit below the viewers"),
    (r"vinum_bt\.viz\b", r"(py_trees|behaviours|vinum_bt\.(tree|robot\.(sim|ros2|replay)))\b", "viewers read the event stream only"),
    (r"(?!vinum_bt\.robot\.ros2\.(adapter|simserver)$).*", r"rclpy\b", "only the ROS 2 adapter and the simulator's ROS 2 server import rclpy"),
    (r"vinum_bt\.(types|errors|yamlpos)$", r"(vinum_bt|behaviours)\.(?!errors$|types$)", "the data and error types sit at the bottom"),
]


def _imports() -> set[tuple[str, str]]:
    found = set()
    for base in ("vinum_bt", "behaviours"):
        for path in sorted((REPO / base).rglob("*.py")):
            parts = path.relative_to(REPO).with_suffix("").parts
            module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            package = module if parts[-1] == "__init__" else module.rpartition(".")[0]
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    found |= {(module, alias.name) for alias in node.names}
                elif isinstance(node, ast.ImportFrom):
                    target = node.module or ""
                    if node.level:  # relative: resolve against the package
                        anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                        target = ".".join(anchor + ([target] if target else []))
                    found.add((module, target))
    return found


def _violations() -> dict[tuple[str, str], str]:
    bad = {}
    for module, target in _imports():
        for who, forbidden, why in RULES:
            if re.match(who, module) and re.match(forbidden, target):
                bad[(module, target)] = why
    return bad


def test_no_module_imports_against_the_layers() -> None:
    new = _violations()
    assert not new, "imports against ARCHITECTURE.md's layers:\n" + "\n".join(f"  {m} imports {t}: {why}" for (m, t), why in sorted(new.items()))


def test_the_checker_sees_a_forbidden_import() -> None:
    pairs = _imports()
    assert ("behaviours.mark", "vinum_bt.types") in pairs and ("vinum_bt.robot.ros2.adapter", "rclpy") in pairs
    assert any(re.match(w, "behaviours.mark") and re.match(f, "vinum_bt.mission.ledger") for w, f, _ in RULES)
