"""Collects the diagnostics of one tree file, so all of its problems are reported at once."""

from __future__ import annotations

from vinum_bt.errors import Diagnostic, Position, VinumError

__all__ = ["Report"]


class Report:
    """Errors and warnings found while loading a tree; :meth:`check` raises them together."""

    def __init__(self) -> None:
        self.errors: list[Diagnostic] = []
        self.warnings: list[Diagnostic] = []
        self.origins: dict[str, Position] = {}  # param -> where --config/--set gave it
        self.uses: dict[Position, Position] = {}  # where such a param is used -> where it was given

    def error(self, where: Position, message: str, hint: str = "") -> None:
        """Record an error at ``where``, or where the user gave the value when it came from --config/--set."""
        origin = self.uses.get(where)
        if origin is not None:
            hint = "; ".join(h for h in (hint, f"the value is used at {where}") if h)
            where = origin
        self.errors.append(Diagnostic(where, message, hint))

    def warning(self, where: Position, message: str, hint: str = "") -> None:
        """Record a warning at ``where`` (the tree still loads)."""
        self.warnings.append(Diagnostic(where, message, hint, severity="warning"))

    def add(self, diagnostic: Diagnostic) -> None:
        """Record an existing diagnostic."""
        (self.warnings if diagnostic.severity == "warning" else self.errors).append(diagnostic)

    def check(self) -> None:
        """Raise one :class:`VinumError` with every error so far, in file order."""
        if self.errors:
            ordered = sorted(self.errors, key=lambda d: (d.where.path, d.where.line, d.where.col))
            unique = list(dict.fromkeys(ordered))
            raise VinumError(unique)
