"""The behaviour catalogue: every leaf type a tree file may name.

A tree file can only instantiate *registered* behaviours; nothing named inside a tree
file is ever imported. The catalogue holds the concrete ``PortsMixin`` classes found in

1. every module of the shipped :mod:`behaviours` package,
2. the modules or classes of the ``vinum_bt.behaviours`` entry-point group (how an
   installed plug-in package adds its own leaves), and
3. the ``.py`` files of directories given with ``--behaviours DIR``,

keyed by class name. Two different classes with the same name are a user error.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import pkgutil
import sys
from collections.abc import Iterable, Sequence
from functools import lru_cache
from importlib.metadata import entry_points
from pathlib import Path
from types import ModuleType

from py_trees.ports import PortsMixin

from vinum_bt.errors import Position, VinumError
from vinum_bt.tree.spec import Catalogue, LeafClass

__all__ = ["catalogue", "ENTRY_POINT_GROUP", "first_doc_line"]

ENTRY_POINT_GROUP = "vinum_bt.behaviours"


def _is_leaf_class(obj: object) -> bool:
    return inspect.isclass(obj) and issubclass(obj, PortsMixin) and hasattr(obj, "INPUT_PORTS") and hasattr(obj, "OUTPUT_PORTS") and not inspect.isabstract(obj)


def _classes_of(module: ModuleType) -> list[LeafClass]:
    return [obj for obj in vars(module).values() if _is_leaf_class(obj) and obj.__module__ == module.__name__]


def _add(found: Catalogue, classes: Iterable[LeafClass], origin: str) -> None:
    for cls in classes:
        other = found.get(cls.__name__)
        if other is not None and other is not cls:
            raise VinumError(
                f"behaviour type '{cls.__name__}' is defined twice: in {other.__module__} and in {cls.__module__}",
                where=Position(origin),
                hint="rename one of the classes",
            )
        found[cls.__name__] = cls


def _import(name: str) -> ModuleType:
    try:
        return importlib.import_module(name)
    except Exception as exc:  # a broken behaviours module must not become a traceback
        raise VinumError(f"cannot import behaviour module {name}: {type(exc).__name__}: {exc}", where=Position(name)) from None


@lru_cache(maxsize=1)
def _installed() -> Catalogue:
    found: Catalogue = {}
    package = _import("behaviours")
    for info in sorted(pkgutil.walk_packages(package.__path__, "behaviours."), key=lambda m: m.name):
        _add(found, _classes_of(_import(info.name)), info.name)
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        try:
            loaded = entry.load()
        except Exception as exc:
            raise VinumError(
                f"cannot load entry point '{entry.name}' ({entry.value}) of group {ENTRY_POINT_GROUP}: {exc}",
                where=Position(entry.value),
            ) from None
        classes = _classes_of(loaded) if isinstance(loaded, ModuleType) else [loaded] if _is_leaf_class(loaded) else []
        if not classes:
            raise VinumError(
                f"entry point '{entry.name}' ({entry.value}) holds no PortsMixin behaviour",
                where=Position(entry.value),
                hint="point it at a module of behaviours or at one behaviour class",
            )
        _add(found, classes, entry.value)
    return found


def _load_file(path: Path) -> ModuleType:
    name = f"vinum_user_behaviours.{path.parent.name}.{path.stem}"
    if name in sys.modules and getattr(sys.modules[name], "__file__", None) == str(path):
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise VinumError(f"cannot load behaviours file {path}", where=Position(str(path)))
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise VinumError(f"cannot import behaviours file {path}: {type(exc).__name__}: {exc}", where=Position(str(path))) from None
    return module


def catalogue(behaviour_dirs: Sequence[Path | str] = ()) -> Catalogue:
    """All registered behaviour classes by type name (shipped, entry points, ``--behaviours`` dirs)."""
    found = dict(_installed())
    for folder in behaviour_dirs:
        directory = Path(folder)
        if not directory.is_dir():
            raise VinumError(f"behaviours directory not found: {directory}", where=Position(str(directory)))
        for path in sorted(directory.glob("*.py")):
            _add(found, _classes_of(_load_file(path.resolve())), str(path))
    return found


def first_doc_line(cls: type) -> str:
    """The first line of a class's docstring ('' when it has none)."""
    doc = inspect.cleandoc(cls.__dict__.get("__doc__") or "")
    return doc.splitlines()[0] if doc else ""
