"""Tree benchmarks: tick cost of a YAML-built tree against the same tree built by hand, and load time.

    .venv/bin/python benchmarks/tree_bench.py

Prints (no assertions; targets from issue 2):

* ticks of a 100-node tree built from YAML vs built by hand with the py_trees API
  (target ratio <= 1.05: building from YAML must add nothing to a tick);
* load + validate + build of a 1000-node YAML tree (target <= 250 ms), next to
  py_trees' own XML parser on the equivalent XML.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import py_trees
from py_trees.common import ParallelPolicy
from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml
from py_trees.ports import CONST_PREFIX

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from behaviours.common import CheckValue, SetValue  # noqa: E402
from vinum_bt.robot.profile import RobotProfile  # noqa: E402
from vinum_bt.runner.context import MissionContext  # noqa: E402
from vinum_bt.tree import build_tree, load_tree, to_xml  # noqa: E402
from vinum_bt.tree.builder import node_factories  # noqa: E402
from vinum_bt.tree.registry import catalogue  # noqa: E402
from vinum_bt.types import Pose2D  # noqa: E402


class _Clock:
    def now(self) -> float:
        return 0.0


class _Robot:
    clock = _Clock()
    profile = RobotProfile("bench", 0.9, (0.0, 0.0))

    def base_pose(self) -> Pose2D:
        return Pose2D(0.0, 0.0)

    def halt(self) -> None:
        pass


def tree_yaml(groups: int) -> str:
    """A parallel of ``groups`` sequences, each writing a key and checking it: 1 + 3*groups nodes."""
    lines = ["name: bench", "tree:", "  parallel:", "    name: Root", "    policy: success_on_all", "    children:"]
    for i in range(groups):
        lines += [
            "      - sequence:",
            f"          name: G{i}",
            "          memory: false",
            "          children:",
            f'            - SetValue: {{name: Set, ports: {{value: {i}, output: "{{k{i}}}"}}}}',
            f'            - CheckValue: {{name: Check, ports: {{value: "{{k{i}}}", expected: {i}}}}}',
        ]
    return "\n".join(lines) + "\n"


def hand_built(groups: int, context: MissionContext) -> py_trees.behaviour.Behaviour:
    """The same tree as :func:`tree_yaml`, written against the py_trees API."""
    sequences = []
    for i in range(groups):
        writer = SetValue(name=f"Root.G{i}.Set", context=context)
        writer.setup_ports({"value": f"/{CONST_PREFIX}{i}", "output": f"/k{i}"})
        checker = CheckValue(name=f"Root.G{i}.Check", context=context)
        checker.setup_ports({"value": f"/k{i}", "expected": f"/{CONST_PREFIX}{i}"})
        sequences.append(py_trees.composites.Sequence(f"Root.G{i}", memory=False, children=[writer, checker]))
    return py_trees.composites.Parallel("Root", policy=ParallelPolicy.SuccessOnAll(), children=sequences)


def tick_times(roots: list[py_trees.behaviour.Behaviour], ticks: int = 200, repeats: int = 9) -> list[float]:
    """Best-of-``repeats`` seconds per tick of each root, measured in turns (so load drifts hit all alike)."""
    best = [float("inf")] * len(roots)
    for _ in range(repeats):
        for i, root in enumerate(roots):
            start = time.perf_counter()
            for _ in range(ticks):
                root.tick_once()
            best[i] = min(best[i], (time.perf_counter() - start) / ticks)
    return best


def best_of(fn, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    folder = Path(tempfile.mkdtemp(prefix="vinum_bench_"))
    context = MissionContext(robot=_Robot())

    start = time.perf_counter()
    catalogue()
    print(f"catalogue import (once per process): {1e3 * (time.perf_counter() - start):.1f} ms")

    small = folder / "t100.yaml"
    small.write_text(tree_yaml(33))
    from_yaml = build_tree(load_tree(small), context)
    by_hand = hand_built(33, context)
    nodes = sum(1 for _ in from_yaml.iterate())
    t_yaml, t_hand = tick_times([from_yaml, by_hand])
    print(f"tick, {nodes}-node tree: YAML-built {1e6 * t_yaml:.1f} us, hand-built {1e6 * t_hand:.1f} us, ratio {t_yaml / t_hand:.3f} (target <= 1.05)")

    big = folder / "t1000.yaml"
    big.write_text(tree_yaml(333))
    spec = load_tree(big)
    nodes = spec.node_count()
    t_load = best_of(lambda: load_tree(big))
    t_total = best_of(lambda: build_tree(load_tree(big), context))
    print(f"load+validate, {nodes}-node YAML tree: {1e3 * t_load:.1f} ms")
    print(f"load+validate+build, {nodes}-node YAML tree: {1e3 * t_total:.1f} ms (target <= 250 ms)")

    xml = folder / "t1000.xml"
    xml.write_text(to_xml(spec))
    registry = node_factories(spec.catalogue, context)
    t_xml = best_of(lambda: parse_behaviour_tree_xml(str(xml), node_registry=registry), repeats=3)
    t_ours_xml = best_of(lambda: build_tree(load_tree(xml), context))
    print(
        f"py_trees' XML parser on the same tree: {1e3 * t_xml:.1f} ms; "
        f"vinum load+validate+build of that XML: {1e3 * t_ours_xml:.1f} ms; "
        f"ratio vinum YAML / py_trees XML {t_total / t_xml:.2f}"
    )


if __name__ == "__main__":
    main()
