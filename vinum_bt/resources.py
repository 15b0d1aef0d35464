"""Where the built-in trees, robot profiles and scenarios live.

In a source checkout (or an editable install) they are the repository's top-level
``trees/`` and ``config/`` folders; after ``pip install .`` they are installed under
``<prefix>/share/vinum_bt``. :func:`data_dir` finds whichever exists, so ``vinum``
works from any folder. Names without a path (``vineyard_row``, ``hyqreal``) resolve
against these folders; anything that looks like a path is used as given.
"""

from __future__ import annotations

import sys
from pathlib import Path

from vinum_bt.errors import Position, VinumError, closest

__all__ = ["data_dir", "tree_path", "config_path", "list_names", "subtree_path"]

_REPO = Path(__file__).resolve().parent.parent


def data_dir() -> Path:
    """The folder holding ``trees/`` and ``config/``."""
    for candidate in (_REPO, Path(sys.prefix) / "share" / "vinum_bt"):
        if (candidate / "trees").is_dir() and (candidate / "config").is_dir():
            return candidate
    raise VinumError("cannot find the built-in trees/ and config/ folders", hint="reinstall with `pip install .`")


def _resolve(name: str | Path, folder: Path, suffixes: tuple[str, ...], what: str) -> Path:
    text = str(name)
    looks_like_path = "/" in text or any(text.endswith(s) for s in suffixes)
    if looks_like_path:
        path = Path(text)
        if not path.is_file():
            raise VinumError(f"{what} file not found: {text}", where=Position(text), hint="check the path")
        return path
    for suffix in suffixes:
        path = folder / f"{text}{suffix}"
        if path.is_file():
            return path
    names = list_names(folder, suffixes)
    hint = closest(text, names) or f"built-in {what}s: {', '.join(names) or 'none'}"
    raise VinumError(f"unknown {what} '{text}'", where=Position(text), hint=hint)


def list_names(folder: Path, suffixes: tuple[str, ...] = (".yaml",)) -> list[str]:
    """The built-in names in ``folder`` (file names without suffix)."""
    if not folder.is_dir():
        return []
    return sorted(p.name[: -len(s)] for p in folder.iterdir() for s in suffixes if p.name.endswith(s))


def tree_path(name: str | Path) -> Path:
    """A tree file: a path, or the name of a built-in tree in ``trees/``."""
    return _resolve(name, data_dir() / "trees", (".yaml", ".yml", ".xml"), "tree")


def subtree_path(name: str) -> Path:
    """A built-in subtree file by name (``row_mission`` -> ``trees/subtrees/row_mission.yaml``)."""
    return _resolve(name, data_dir() / "trees" / "subtrees", (".yaml", ".yml", ".xml"), "built-in subtree")


def config_path(kind: str, name: str | Path) -> Path:
    """A config file of ``kind`` (``robots``, ``scenarios``, ``ros2``): a path or a built-in name."""
    return _resolve(name, data_dir() / "config" / kind, (".yaml", ".yml"), kind.rstrip("s"))
