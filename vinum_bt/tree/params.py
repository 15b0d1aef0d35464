"""Tree parameters: ``${name}`` substitution and where the values come from.

A tree file's ``params:`` are defaults; a config file (``--config FILE``, a YAML
mapping of names to values, optionally under a ``params:`` key) overrides them, and
``--set name=value`` (parsed by :func:`parse_set`) overrides both. Every string in the
file may contain ``${name}``; a string that is exactly ``${name}`` becomes the param's
own value (keeping its type: ``retries: ${n}`` is an int), otherwise the param is
formatted into the string.

Values given from outside the file keep where they were given (the config file's
line, or the ``--set NAME=VALUE`` argument itself): :func:`substitute` records each
place such a value lands in ``uses``, and the tree's report moves an error found
there to where the user wrote the value.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vinum_bt.errors import Diagnostic, Position, VinumError, closest
from vinum_bt.yamlpos import PosDict, PosList, load_yaml, load_yaml_text

__all__ = ["parse_set", "yaml_scalar", "load_config_params", "substitute", "PARAM_PATTERN"]

PARAM_PATTERN = re.compile(r"\$\{([^}]*)\}")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
MAX_SET_LENGTH = 1000
"""The longest value a ``--set`` argument may carry."""


def yaml_scalar(text: str, where: str = "<value>") -> Any:
    """``text`` read as one YAML value (``3`` -> int, ``true`` -> bool, ``a`` -> str)."""
    value = load_yaml_text(text, where)
    return "" if value is None and not text.strip() else value


def parse_set(items: list[str]) -> PosDict:
    """``["a=1", "b=x"]`` from ``--set`` options -> ``{"a": 1, "b": "x"}`` (YAML-typed values).

    The result is a :class:`PosDict` whose positions are the ``--set`` arguments.
    """
    result = PosDict()
    result.pos, result.key_pos, result.value_pos = Position("--set"), {}, {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not _NAME.match(name):
            raise VinumError(
                f"bad --set item '{item}': expected name=value with a param name",
                where=Position("--set"),
                hint="e.g. --set nav_retries=3",
            )
        shown = "".join(c if c.isprintable() else repr(c)[1:-1] for c in (item if len(item) <= 60 else item[:60] + "..."))
        where = Position(f"--set {shown}")
        if len(text) > MAX_SET_LENGTH:
            raise VinumError(
                f"the value of --set {name} is {len(text)} characters long; at most {MAX_SET_LENGTH}", where=Position(f"--set {name}"), hint="pass long values in a --config file"
            )
        result[name] = yaml_scalar(text, where.path)
        result.key_pos[name] = result.value_pos[name] = where
    return result


def load_config_params(path: str | Path) -> PosDict:
    """The param values of a config file (a mapping, optionally under ``params:``), positioned."""
    data = load_yaml(path)
    if isinstance(data, PosDict) and set(data) == {"params"} and isinstance(data["params"], PosDict):
        data = data["params"]
    if data is None:
        empty = PosDict()
        empty.pos, empty.key_pos, empty.value_pos = Position(str(path)), {}, {}
        return empty
    if not isinstance(data, PosDict):
        where = getattr(data, "pos", Position(str(path)))
        raise VinumError([Diagnostic(where, "a config file must be a mapping of param names to values")])
    bad = [Diagnostic(data.key_pos_of(k), f"param name {k!r} is not a valid name") for k in data if not isinstance(k, str)]
    if bad:
        raise VinumError(bad)
    return data


def _substitute_text(text: str, params: dict[str, Any], where: Position, report: Callable[[Diagnostic], None], origins: dict[str, Position], uses: dict[Position, Position]) -> Any:
    whole = PARAM_PATTERN.fullmatch(text)
    names = PARAM_PATTERN.findall(text)
    for name in names:
        if name in origins:
            uses[where] = origins[name]
        if name not in params:
            hint = closest(name, params) or (f"params: {', '.join(sorted(params))}" if params else "add it under params:")
            report(Diagnostic(where, f"undefined param '${{{name}}}'", hint))
    if any(name not in params for name in names):
        return text
    if whole:
        return params[whole.group(1)]
    return PARAM_PATTERN.sub(lambda m: str(params[m.group(1)]), text)


def substitute(
    data: Any,
    params: dict[str, Any],
    report: Callable[[Diagnostic], None],
    where: Position,
    origins: dict[str, Position] | None = None,
    uses: dict[Position, Position] | None = None,
) -> Any:
    """Replace ``${name}`` in every string of ``data`` (in place for mappings and lists).

    ``origins`` maps the params given from outside the file to where they were given;
    each place one of them is used is recorded in ``uses`` (use -> origin).
    """
    origins = {} if origins is None else origins
    uses = {} if uses is None else uses
    if isinstance(data, str):
        return _substitute_text(data, params, where, report, origins, uses) if "${" in data else data
    if isinstance(data, PosDict):
        for key in list(data):
            data[key] = substitute(data[key], params, report, data.pos_of(key), origins, uses)
    elif isinstance(data, PosList):
        for i, item in enumerate(data):
            data[i] = substitute(item, params, report, data.pos_of(i), origins, uses)
    return data
