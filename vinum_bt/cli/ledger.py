"""``vinum ledger FILE``: print a per-vine ledger, or export it as CSV or GeoJSON."""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``vinum ledger``."""
    p = subparsers.add_parser(
        "ledger",
        help="print or export a per-vine ledger",
        description="Print the per-vine ledger that `vinum run --ledger FILE` keeps (one row per vine: where it is, "
        "its status and why, the arrival error, attempts), or export it: --csv for a spreadsheet, "
        "--geojson for a map (longitude/latitude when the vineyard is georeferenced). "
        "Example: vinum ledger row3.sqlite --csv > row3.csv",
    )
    p.add_argument("file", help="ledger file written by `vinum run --ledger`")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true", help="write CSV to stdout")
    fmt.add_argument("--geojson", action="store_true", help="write GeoJSON to stdout")
    p.set_defaults(func=ledger_command)


def ledger_command(args: argparse.Namespace) -> int:
    """Print the ledger in the chosen format."""
    from rich.console import Console
    from rich.table import Table

    from vinum_bt.mission.ledger import Ledger

    records = Ledger.read(args.file)
    if args.csv:
        print(Ledger.to_csv(records), end="")
        return 0
    if args.geojson:
        georeference = Ledger.read_georeference(args.file)
        if georeference is None:
            print("note: the vineyard config gives no georeference: the GeoJSON holds local map metres, not longitude/latitude", file=sys.stderr)
        print(json.dumps(Ledger.to_geojson(records, georeference), indent=2))
        return 0
    table = Table(title=f"ledger {args.file}")
    for column in ("vine", "x (m)", "y (m)", "status", "reason", "error (cm)", "attempts"):
        table.add_column(column)
    for r in records:
        error = "" if r.arrival_error_m is None else f"{100 * r.arrival_error_m:.1f}"
        table.add_row(str(r.id), f"{r.x:.2f}", f"{r.y:.2f}", r.status.value, r.reason, error, str(r.attempts))
    Console().print(table)
    counts = {s: sum(r.status.value == s for r in records) for s in ("pending", "reached", "pruned", "skipped", "failed", "suspected_missing")}
    print(", ".join(f"{n} {s}" for s, n in counts.items()) + f" of {len(records)} vines")
    return 0
