"""The sweep spec: which trees, params, scenarios, robot profiles and seeds to run (docs/sweeps.md).

A spec is a YAML mapping::

    name: closed_vs_open            # optional; default the file's stem
    tree: vineyard_row              # default tree of every variant
    variants:                       # optional; default one variant named after the tree
      paper: {params: {closed_loop: false, row_method: determinant}}
      ours: {tree: vineyard_row, params: {closed_loop: true}}
    params:                         # crossed with every variant
      residual_tolerance: [0.02, 0.03]   # a list: each value
      min_views: {range: [1, 3]}         # an inclusive range (step 1, or [start, stop, step])
      look_ahead: {uniform: [1.5, 2.5]}  # random: uniform, log_uniform, randint, choice
      nav_timeout: 60.0                  # a scalar: fixed for all runs
    samples: 4                      # how many random draws (required with random params)
    sample_seed: 0
    scenarios: [default_row, fog]   # built-in names or files (relative to the spec)
    profiles: [hyqreal]
    seeds: 20                       # 0..19, or a list of seeds
    max_time: 900                   # mission seconds per run

:func:`load_spec` checks all of it before any run starts and raises one
:class:`~vinum_bt.errors.VinumError` with every problem at its ``file:line:col``: an
unknown key, param, tree, scenario or profile (with the closest name), an empty list
or range, a value of the wrong type for the param (or one the tree refuses, such as a
choice that does not exist).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.tree.report import Report
from vinum_bt.yamlpos import PosDict, PosList, load_yaml

__all__ = ["Variant", "Distribution", "SweepSpec", "load_spec", "locate", "is_path", "DISTRIBUTIONS", "TOP_KEYS"]

TOP_KEYS = ("name", "tree", "variants", "params", "samples", "sample_seed", "scenarios", "profiles", "seeds", "max_time")
DISTRIBUTIONS = ("uniform", "log_uniform", "randint", "choice")
_VARIANT_KEYS = ("tree", "params")


@dataclass(frozen=True)
class Variant:
    """A named tree with fixed param values."""

    name: str
    tree: str
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Distribution:
    """A random param: ``uniform [lo, hi]``, ``log_uniform [lo, hi]``, ``randint [lo, hi]`` (inclusive) or ``choice [...]``."""

    kind: str
    args: tuple[Any, ...]

    def draw(self, rng: Any) -> Any:
        """One value, drawn with the numpy Generator ``rng``."""
        if self.kind == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        lo, hi = self.args
        if self.kind == "randint":
            return int(rng.integers(lo, hi + 1))
        if self.kind == "log_uniform":
            return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
        return float(rng.uniform(lo, hi))


@dataclass
class SweepSpec:
    """A checked spec. ``grid`` holds every listed param's values (a fixed one has one value)."""

    name: str
    source: str
    base: str  # the spec's folder: tree, scenario and profile paths are relative to it
    variants: list[Variant]
    grid: dict[str, list[Any]]
    random: dict[str, Distribution]
    samples: int
    sample_seed: int
    scenarios: list[str]
    profiles: list[str]
    seeds: list[int]
    max_time: float


def is_path(text: str) -> bool:
    """True when a tree, scenario or profile is named by a file path rather than a built-in name."""
    return "/" in text or text.endswith((".yaml", ".yml", ".xml"))


def locate(text: str, base: str | Path) -> str:
    """A tree, scenario or profile as written in a spec: a name stays a name, a relative path is relative to ``base``."""
    if not is_path(text) or Path(text).is_absolute():
        return text
    return str(Path(base) / text)


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    return type(value).__name__


def _type_problem(name: str, value: Any, default: Any) -> str:
    """Why ``value`` cannot be param ``name`` whose default is ``default`` ('' when it can)."""
    if default is None:
        return ""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif isinstance(default, str):
        ok = isinstance(value, str)
    else:
        ok = type(value) is type(default)
    if ok:
        return ""
    want = "a whole number" if isinstance(default, int) and not isinstance(default, bool) else f"a {_kind(default)}"
    return f"param '{name}' takes {want} (default {default!r}), not {value!r}"


class _Checker:
    """Reads one spec file into a :class:`SweepSpec`, collecting every problem."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.base = path.parent
        self.report = Report()
        self.trees: dict[str, dict[str, Any] | None] = {}  # resolved tree -> its default params (None: broken)

    def err(self, where: Position, message: str, hint: str = "") -> None:
        self.report.error(where, message, hint)

    def resolve(self, text: str) -> str:
        return locate(text, self.base)

    def reposition(self, exc: VinumError, where: Position, what: str) -> None:
        """Report ``exc``: a diagnostic about the name itself moves to ``where``; one inside a file keeps its place."""
        for d in exc.diagnostics:
            inside = d.where.line > 0
            self.err(d.where if inside else where, d.message if inside else f"{what}: {d.message}", d.hint)

    # -- the pieces -----------------------------------------------------------------

    def string_list(self, data: PosDict, key: str, default: list[str] | None) -> list[tuple[str, Position]]:
        if key not in data:
            if default is None:
                self.err(data.pos, f"missing '{key}:'", f"add '{key}:' with a list of names")
            return [(v, data.pos) for v in default or []]
        value = data[key]
        if isinstance(value, str):
            return [(value, data.pos_of(key))]
        if not isinstance(value, PosList):
            self.err(data.pos_of(key), f"'{key}' must be a list of names, not {value!r}")
            return []
        if not value:
            self.err(data.pos_of(key), f"'{key}' is empty: the sweep would run nothing", f"list at least one of the {key}")
        out: list[tuple[str, Position]] = []
        for i, item in enumerate(value):
            if not isinstance(item, str) or not item:
                self.err(value.pos_of(i), f"{key} item must be a name or a path, not {item!r}")
            elif item in [o for o, _ in out]:
                self.err(value.pos_of(i), f"{key} item '{item}' is listed twice")
            else:
                out.append((item, value.pos_of(i)))
        return out

    def check_files(self, kind: str, items: list[tuple[str, Position]]) -> list[str]:
        from vinum_bt.robot.profile import load_profile
        from vinum_bt.robot.sim.scenario import load_scenario

        load = {"scenarios": load_scenario, "robots": load_profile}[kind]
        what = {"scenarios": "scenario", "robots": "profile"}[kind]
        out = []
        for text, where in items:
            resolved = self.resolve(text)
            try:
                load(resolved)
            except VinumError as exc:
                self.reposition(exc, where, what)
            out.append(text)
        return out

    def tree_params(self, tree: str, where: Position) -> dict[str, Any] | None:
        """The default params of ``tree`` (loaded once); None when it does not load."""
        if tree not in self.trees:
            from vinum_bt.tree import load_tree

            try:
                self.trees[tree] = load_tree(tree).params
            except VinumError as exc:
                self.reposition(exc, where, "tree")
                self.trees[tree] = None
        return self.trees[tree]

    def whole(self, data: PosDict, key: str, default: int, low: int) -> int:
        value = data.get(key, default)
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            self.err(data.pos_of(key), f"'{key}' must be a whole number >= {low}, not {value!r}")
            return default
        return value

    def seeds(self, data: PosDict) -> list[int]:
        value = data.get("seeds", 1)
        where = data.pos_of("seeds")
        if isinstance(value, int) and not isinstance(value, bool):
            if value < 1:
                self.err(where, f"'seeds: {value}' runs nothing", "give a count >= 1 (seeds 0..N-1) or a list of seeds")
            return list(range(value))
        if not isinstance(value, PosList):
            self.err(where, f"'seeds' must be a count or a list of whole numbers, not {value!r}")
            return []
        if not value:
            self.err(where, "'seeds' is empty: the sweep would run nothing", "list at least one seed")
        out: list[int] = []
        for i, seed in enumerate(value):
            if isinstance(seed, bool) or not isinstance(seed, int):
                self.err(value.pos_of(i), f"a seed must be a whole number, not {seed!r}")
            elif seed in out:
                self.err(value.pos_of(i), f"seed {seed} is listed twice")
            else:
                out.append(seed)
        return out

    def values(self, name: str, value: Any, where: Position) -> tuple[list[tuple[Any, Position]], Distribution | None]:
        """A param's listed values (with positions), or its distribution."""
        if isinstance(value, PosList):
            if not value:
                self.err(where, f"param '{name}' has an empty list: the grid would be empty", "list at least one value")
            out: list[tuple[Any, Position]] = []
            for i, item in enumerate(value):
                if any(type(v) is type(item) and v == item for v, _ in out):  # 1 and true are different values
                    self.err(value.pos_of(i), f"param '{name}' lists {item!r} twice")
                else:
                    out.append((item, value.pos_of(i)))
            return out, None
        if not isinstance(value, PosDict):
            return [(value, where)], None
        keys = list(value)
        if len(keys) != 1 or keys[0] not in ("range", *DISTRIBUTIONS):
            bad = next((k for k in keys if k not in ("range", *DISTRIBUTIONS)), keys[-1] if keys else "")
            hint = closest(str(bad), ("range", *DISTRIBUTIONS)) or f"use a list, or one of: range, {', '.join(DISTRIBUTIONS)}"
            self.err(value.key_pos_of(bad) if keys else where, f"param '{name}': expected one of range, {', '.join(DISTRIBUTIONS)}", hint)
            return [], None
        kind = keys[0]
        args, at = value[kind], value.pos_of(kind)
        if not isinstance(args, PosList) or not args:
            self.err(at, f"param '{name}': {kind} takes a list, e.g. {kind}: [1, 3]")
            return [], None
        if kind == "choice":
            return [], Distribution(kind, tuple(args))
        numbers = all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in args)
        if kind == "range":
            if not numbers or len(args) not in (2, 3):
                self.err(at, f"param '{name}': range takes [start, stop] or [start, stop, step] numbers, not {list(args)!r}")
                return [], None
            start, stop = args[0], args[1]
            step = args[2] if len(args) == 3 else 1
            if step <= 0:
                self.err(at, f"param '{name}': the range step must be positive, not {step!r}")
                return [], None
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            if count < 1:
                self.err(at, f"param '{name}': range {list(args)!r} is empty: the grid would be empty", "start must not be above stop")
                return [], None
            whole = all(isinstance(a, int) for a in args)
            return [((start + i * step) if whole else round(start + i * step, 12), at) for i in range(count)], None
        if not numbers or len(args) != 2 or args[0] > args[1] or (kind == "log_uniform" and args[0] <= 0):
            self.err(at, f"param '{name}': {kind} takes [low, high] numbers with low <= high" + (" > 0" if kind == "log_uniform" else "") + f", not {list(args)!r}")
            return [], None
        if kind == "randint" and not all(isinstance(a, int) for a in args):
            self.err(at, f"param '{name}': randint takes whole numbers, not {list(args)!r}")
            return [], None
        return [], Distribution(kind, tuple(args))

    def check_value(self, variant: Variant, defaults: dict[str, Any], name: str, value: Any, where: Position) -> None:
        """``value`` has the param's type and the variant's tree accepts it."""
        problem = _type_problem(name, value, defaults.get(name))
        if problem:
            self.err(where, problem)
            return
        from vinum_bt.tree import load_tree

        try:
            load_tree(self.resolve(variant.tree), params={**variant.params, name: value})
        except VinumError as exc:
            for d in exc.diagnostics:
                self.err(where, f"param '{name}' = {value!r}: the tree refuses it: {d.message} (at {d.where})", d.hint)

    def known(self, variant: Variant, defaults: dict[str, Any], name: Any, where: Position) -> bool:
        if name in defaults:
            return True
        hint = closest(str(name), defaults) or f"params of {Path(variant.tree).stem}: {', '.join(defaults)}"
        self.err(where, f"unknown param '{name}' for tree {variant.tree}", hint)
        return False

    # -- the whole file ---------------------------------------------------------------

    def variants(self, data: PosDict) -> list[tuple[Variant, Position]]:
        default_tree = data.get("tree")
        if default_tree is not None and not isinstance(default_tree, str):
            self.err(data.pos_of("tree"), f"'tree' must be a tree name or file, not {default_tree!r}")
            default_tree = None
        raw = data.get("variants")
        if raw is None:
            if default_tree is None:
                self.err(data.pos, "the spec names no tree", "add 'tree: vineyard_row' (or 'variants:' each with a tree)")
                return []
            variant = Variant(Path(default_tree).stem, default_tree)
            self.tree_params(self.resolve(variant.tree), data.pos_of("tree"))
            return [(variant, data.pos_of("tree"))]
        if not isinstance(raw, PosDict) or not raw:
            self.err(data.pos_of("variants"), "'variants' must be a mapping of names to {tree, params}", "e.g. variants: {ours: {params: {closed_loop: true}}}")
            return []
        out = []
        for name, body in raw.items():
            where = raw.key_pos_of(name)
            body = PosDict() if body is None else body
            if not isinstance(body, PosDict):
                self.err(raw.pos_of(name), f"variant '{name}' must be a mapping with 'tree:' and/or 'params:'")
                continue
            body.pos = getattr(body, "pos", where)
            for key in body:
                if key not in _VARIANT_KEYS:
                    self.err(body.key_pos_of(key), f"unknown key '{key}' of variant '{name}'", closest(str(key), _VARIANT_KEYS) or "a variant has 'tree:' and 'params:'")
            tree = body.get("tree", default_tree)
            if not isinstance(tree, str):
                self.err(body.pos_of("tree") if "tree" in body else where, f"variant '{name}' has no tree", "give it 'tree:' or add a top-level 'tree:'")
                continue
            params = body.get("params") or PosDict()
            if not isinstance(params, PosDict):
                self.err(body.pos_of("params"), f"the params of variant '{name}' must be a mapping of names to values")
                continue
            tree_where = body.pos_of("tree") if "tree" in body else data.pos_of("tree")
            variant = Variant(str(name), tree, dict(params))
            defaults = self.tree_params(self.resolve(tree), tree_where)
            if defaults is not None:
                for key, value in params.items():
                    if isinstance(value, (PosList, PosDict)):
                        self.err(params.pos_of(key), f"variant '{name}': param '{key}' must be one value (vary params under the top-level 'params:')")
                    elif self.known(variant, defaults, key, params.key_pos_of(key)):
                        self.check_value(Variant(variant.name, variant.tree), defaults, str(key), value, params.pos_of(key))
            out.append((variant, where))
        return out

    def read(self) -> SweepSpec:
        data = load_yaml(self.path)
        if not isinstance(data, PosDict):
            raise VinumError(
                [
                    Diagnostic(
                        getattr(data, "pos", Position(str(self.path), 1, 1)), "a sweep spec must be a mapping (tree, params, scenarios, profiles, seeds ...)", "see docs/sweeps.md"
                    )
                ]
            )
        for key in data:
            if key not in TOP_KEYS:
                self.err(data.key_pos_of(key), f"unknown key '{key}'", closest(str(key), TOP_KEYS) or f"spec keys: {', '.join(TOP_KEYS)}")
        name = data.get("name", self.path.stem)
        if not isinstance(name, str) or not name:
            self.err(data.pos_of("name"), f"'name' must be a string, not {name!r}")
            name = self.path.stem
        variants = self.variants(data)
        scenarios = self.check_files("scenarios", self.string_list(data, "scenarios", ["default_row"]))
        profiles = self.check_files("robots", self.string_list(data, "profiles", ["hyqreal"]))
        seeds = self.seeds(data)
        samples = self.whole(data, "samples", 0, 1) if "samples" in data else 0
        sample_seed = self.whole(data, "sample_seed", 0, 0)
        max_time = data.get("max_time", 900.0)
        if isinstance(max_time, bool) or not isinstance(max_time, (int, float)) or max_time <= 0:
            self.err(data.pos_of("max_time"), f"'max_time' must be a positive number of mission seconds, not {max_time!r}")
            max_time = 900.0
        grid, random = self.params(data, variants)
        if random and not samples:
            first = next(iter(random))
            self.err(data["params"].pos_of(first), f"param '{first}' is random but the spec has no 'samples:'", "add 'samples: N' (how many random draws)")
        if samples and not random:
            self.err(data.pos_of("samples"), "'samples' is given but no param is random", "remove it, or give a param uniform/log_uniform/randint/choice")
        self.report.check()
        return SweepSpec(name, str(self.path), str(self.base), [v for v, _ in variants], grid, random, samples, sample_seed, scenarios, profiles, seeds, float(max_time))

    def params(self, data: PosDict, variants: list[tuple[Variant, Position]]) -> tuple[dict[str, list[Any]], dict[str, Distribution]]:
        raw = data.get("params")
        if raw is None:
            return {}, {}
        if not isinstance(raw, PosDict):
            self.err(data.pos_of("params"), "'params' must be a mapping of param names to values, lists, ranges or distributions")
            return {}, {}
        grid: dict[str, list[Any]] = {}
        random: dict[str, Distribution] = {}
        for name, value in raw.items():
            listed, dist = self.values(str(name), value, raw.pos_of(name))
            for variant, _ in variants:
                defaults = self.tree_params(self.resolve(variant.tree), raw.pos)
                if defaults is None or not self.known(variant, defaults, name, raw.key_pos_of(name)):
                    continue
                if name in variant.params:
                    self.err(raw.key_pos_of(name), f"param '{name}' is varied here and fixed by variant '{variant.name}'", "keep one of the two")
                    continue
                if dist is not None:
                    self.check_distribution(variant, defaults, str(name), dist, raw[name].pos_of(dist.kind))
                for item, where in listed:
                    self.check_value(variant, defaults, str(name), item, where)
            if dist is not None:
                random[str(name)] = dist
            elif listed:
                grid[str(name)] = [v for v, _ in listed]
        return grid, random

    def check_distribution(self, variant: Variant, defaults: dict[str, Any], name: str, dist: Distribution, where: Position) -> None:
        if dist.kind == "choice":
            for item in dist.args:
                self.check_value(variant, defaults, name, item, where)
            return
        self.check_value(variant, defaults, name, dist.args[0] if dist.kind == "randint" else float(dist.args[0]), where)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep spec; every problem is one positioned diagnostic of one VinumError."""
    return _Checker(Path(path)).read()
