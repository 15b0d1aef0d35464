"""Load a tree file: read it (YAML or BT.CPP XML), follow imports, substitute params, validate.

:func:`load_tree` is the one way a tree file becomes a :class:`~vinum_bt.tree.spec.TreeSpec`.
It checks everything that can be checked before a single node exists -- node types,
fields, ports and their types, references, subtrees, imports, params -- and raises
one :class:`~vinum_bt.errors.VinumError` that lists *every* error of the file with its
``path:line:col``; warnings stay on ``spec.warnings``.

Files are parsed with safe loaders only, and only behaviours of the catalogue
(:mod:`vinum_bt.tree.registry`) can be named: a tree file never imports code.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.resources import subtree_path, tree_path
from vinum_bt.tree.nodes import NodeParser
from vinum_bt.tree.params import load_config_params, substitute
from vinum_bt.tree.registry import catalogue as behaviour_catalogue
from vinum_bt.tree.report import Report
from vinum_bt.tree.spec import Catalogue, NodeSpec, Template, TreeSpec
from vinum_bt.tree.wiring import Expander
from vinum_bt.tree.xmlread import read_xml_tree
from vinum_bt.yamlpos import PosDict, PosList, load_yaml_text, read_text

__all__ = ["load_tree", "read_tree_file", "TOP_LEVEL_KEYS"]

TOP_LEVEL_KEYS = ("name", "description", "defaults", "imports", "params", "subtrees", "tree")
DEFAULT_KEYS = ("scenario", "profile")  # what `defaults:` may choose for `vinum run` (the simulated world, the robot)


def read_tree_file(path: Path) -> Any:
    """The positioned data of a YAML or XML tree file (a syntax error is a VinumError)."""
    text = read_text(path)
    if path.suffix.lower() == ".xml":
        return read_xml_tree(text, str(path))
    return load_yaml_text(text, str(path))


def _kind_of(value: Any) -> str:
    if isinstance(value, list):
        return "a list"
    return f"the {type(value).__name__} {value!r}"


class _Loader:
    def __init__(self, catalogue: Catalogue) -> None:
        self.report = Report()
        self.parser = NodeParser(catalogue, self.report)
        self.catalogue = catalogue
        self.docs: list[tuple[Path, PosDict]] = []  # every file, importers after their imports
        self.defaults: dict[str, Any] = {}
        self.default_pos: dict[str, Position] = {}
        self.broken_templates: set[str] = set()

    def read(self, path: Path, chain: tuple[Path, ...], main: bool, where: Position | None = None) -> PosDict | None:
        data = read_tree_file(path) if where is None else self._read_import(path, where)
        if data is None and where is not None:
            return None
        source = str(path)
        if data is None:
            self.report.error(Position(source, 1, 1), "the tree file is empty", "a tree file needs at least `tree:`")
            return None
        if not isinstance(data, PosDict):
            self.report.error(
                getattr(data, "pos", Position(source, 1, 1)),
                f"a tree file must be a mapping (name, params, subtrees, tree ...), not {_kind_of(data)}",
            )
            return None
        for key in data:
            if key not in TOP_LEVEL_KEYS:
                hint = closest(str(key), TOP_LEVEL_KEYS) or f"top-level keys: {', '.join(TOP_LEVEL_KEYS)}"
                self.report.error(data.key_pos_of(key), f"unknown top-level key '{key}'", hint)
        if main and "tree" not in data:
            self.report.error(data.pos, "the tree file has no `tree:` (the root node)")
        if not main and "tree" in data:
            self.report.warning(data.key_pos_of("tree"), f"the `tree:` of imported file {path.name} is ignored")
        self._imports(path, data, (*chain, path.resolve()))
        self._params(data)
        self.docs.append((path, data))
        return data

    def _read_import(self, path: Path, where: Position) -> Any:
        try:
            return read_tree_file(path)
        except VinumError as exc:
            if not path.is_file():
                self.report.error(where, f"import not found: {path}", "imports are relative to the importing file; a bare name (row_mission) imports a built-in subtree file")
            else:
                for diagnostic in exc.diagnostics:
                    self.report.add(diagnostic)
            return None

    def _imports(self, path: Path, data: PosDict, chain: tuple[Path, ...]) -> None:
        imports = data.get("imports")
        if imports is None:
            return
        if not isinstance(imports, PosList):
            self.report.error(data.pos_of("imports"), "`imports` must be a list of file paths")
            return
        for i, item in enumerate(imports):
            where = imports.pos_of(i)
            if not isinstance(item, str) or not item:
                self.report.error(where, f"an import must be a file path, not {item!r}")
                continue
            target = path.parent / item
            if "/" not in item and not Path(item).suffix:  # a bare name: a built-in subtree file
                try:
                    target = subtree_path(item)
                except VinumError as exc:
                    self.report.error(where, f"no built-in subtree file '{item}'", exc.diagnostics[0].hint)
                    continue
            if target.resolve() in chain:
                cycle = " -> ".join(p.name for p in (*chain[chain.index(target.resolve()) :], target.resolve()))
                self.report.error(where, f"import cycle: {cycle}", "remove one of the imports")
                continue
            if any(target.resolve() == p.resolve() for p, _ in self.docs):
                continue  # already imported through another file
            self.read(target, chain, main=False, where=where)

    def _params(self, data: PosDict) -> None:
        params = data.get("params")
        if params is None:
            return
        if not isinstance(params, PosDict):
            self.report.error(data.pos_of("params"), "`params` must be a mapping of names to default values")
            return
        for key, value in params.items():
            if not isinstance(key, str) or not key.isidentifier():
                self.report.error(params.key_pos_of(key), f"param name {key!r} is not a valid name")
                continue
            self.defaults[key] = value
            self.default_pos[key] = params.pos_of(key)

    def templates(self) -> dict[str, Template]:
        templates: dict[str, Template] = {}
        for _, data in self.docs:
            subtrees = data.get("subtrees")
            if subtrees is None:
                continue
            if not isinstance(subtrees, PosDict):
                self.report.error(data.pos_of("subtrees"), "`subtrees` must be a mapping of name to template")
                continue
            for sid, body in subtrees.items():
                where = subtrees.key_pos_of(sid)
                if not isinstance(sid, str) or not sid:
                    self.report.error(where, f"a subtree name must be a string, not {sid!r}")
                    continue
                if sid in templates:
                    self.report.error(where, f"subtree '{sid}' is defined twice (also at {templates[sid].pos})")
                    continue
                template = self._template(sid, body, where)
                if template is None:
                    self.broken_templates.add(sid)
                else:
                    templates[sid] = template
        return templates

    def _template(self, sid: str, body: Any, where: Position) -> Template | None:
        if not isinstance(body, PosDict) or "tree" not in body:
            self.report.error(where, f"subtree '{sid}' must be a mapping with `tree:` (and optional `ports:`)")
            return None
        for key in body:
            if key not in ("ports", "tree"):
                hint = closest(str(key), ("ports", "tree")) or "a subtree has `ports:` and `tree:`"
                self.report.error(body.key_pos_of(key), f"unknown key '{key}' of subtree '{sid}'", hint)
        root = self.parser.parse(body["tree"], body.pos_of("tree"))
        if root is None:
            return None
        holder = NodeSpec("subtree", "subtree", where)
        self.parser.ports_of(body, holder, None)
        return Template(sid, root, where, holder.ports, holder.port_pos)


def _resolve_params(loader: _Loader, main_pos: Position, config: str | Path | None, params: dict | None) -> dict[str, Any]:
    resolved = dict(loader.defaults)
    for given in (load_config_params(config) if config is not None else None, params):
        if not given:
            continue
        for name in given:
            where = given.key_pos_of(name) if isinstance(given, PosDict) else Position("--set")
            if name not in loader.defaults:
                hint = closest(name, loader.defaults) or "the tree declares no such param under params:"
                loader.report.error(where, f"unknown param '{name}' for {main_pos.path}", hint)
                continue
            resolved[name] = given[name]
            if isinstance(given, PosDict):
                loader.report.origins[name] = given.pos_of(name)
    return resolved


def _run_defaults(main: PosDict) -> dict[str, str]:
    """The main file's ``defaults:`` (scenario and profile names for ``vinum run``); an imported file's are not read."""
    data = main.get("defaults")
    if data is None:
        return {}
    if not isinstance(data, PosDict):
        raise VinumError([Diagnostic(main.pos_of("defaults"), "`defaults` must be a mapping, e.g. {scenario: lab_red_balls, profile: aliengo}")])
    problems = []
    for key, value in data.items():
        if key not in DEFAULT_KEYS:
            problems.append(Diagnostic(data.key_pos_of(key), f"unknown default '{key}'", closest(str(key), DEFAULT_KEYS) or f"defaults: {', '.join(DEFAULT_KEYS)}"))
        elif not isinstance(value, str) or not value:
            problems.append(Diagnostic(data.pos_of(key), f"default {key} must be a name or a path, not {value!r}"))
    if problems:
        raise VinumError(problems)
    return dict(data)


def load_tree(
    path: str | Path,
    *,
    params: dict | None = None,
    config: str | Path | None = None,
    behaviour_dirs: Sequence[Path] = (),
) -> TreeSpec:
    """Read, substitute and validate a tree file (YAML or BT.CPP v4 XML) into a TreeSpec.

    ``path`` is a file or the name of a built-in tree. Param values come from the
    file's ``params:`` (and those of imported files), then ``config``, then ``params``.
    Raises one :class:`VinumError` carrying every error of the file.
    """
    file = tree_path(path)
    catalogue = behaviour_catalogue(behaviour_dirs)
    loader = _Loader(catalogue)
    main = loader.read(file, (), main=True)
    if main is None:
        loader.report.check()  # read() reported why
        raise VinumError(f"cannot read the tree {file}", where=Position(str(file)))
    resolved = _resolve_params(loader, main.pos, config, params)
    for _, data in loader.docs:
        for key in ("name", "description", "imports", "subtrees", "tree", "defaults"):
            if key in data:
                data[key] = substitute(data[key], resolved, loader.report.add, data.pos_of(key), loader.report.origins, loader.report.uses)
    loader.report.check()
    templates = loader.templates()
    root = loader.parser.parse(main["tree"], main.pos_of("tree"))
    expander = Expander(templates, catalogue, loader.report, loader.broken_templates)
    plan = expander.expand(root) if root is not None else None
    loader.report.check()
    if root is None or plan is None:  # every cause was reported above
        raise VinumError(f"cannot build the tree {file}", where=Position(str(file)))
    defaults = _run_defaults(main)
    name, description = main.get("name") or file.stem, main.get("description") or ""
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise VinumError([Diagnostic(main.pos_of(key), f"`{key}` must be a string, not {value!r}")])
    return TreeSpec(
        name=name,
        description=description,
        source=str(file),
        params=resolved,
        defaults=defaults,
        root=root,
        plan=plan,
        subtrees=templates,
        catalogue=catalogue,
        warnings=sorted(set(loader.report.warnings), key=lambda d: (d.where.path, d.where.line, d.where.col)),
        files=[str(file), *dict.fromkeys(str(p) for p, _ in loader.docs if p != file)],
    )
