"""The end-of-run report: one self-contained HTML page, and the same numbers as JSON.

Built only from a run's events (live, or read back from a trial log), through the
same :class:`~vinum_bt.trial.TrialState` the live viewers use, so the report
agrees with what the operator saw. It holds

* the headline of what the mission left undone, when it did (the ``run_ended`` event's
  ``incomplete``: skipped, failed or suspected-missing vines; such a run exits 4);
* the summary: how the run ended, mission time, ticks, vines pruned / skipped /
  failed / still pending, the arrival error over the vines where it is known (mean,
  std, max: the paper's measure), the distance walked;
* the per-vine table: status, reason, arrival error, time spent with it as the
  current vine;
* a top-down plot (matplotlib, embedded as a base64 PNG): the robot's path, the
  detections, the vines coloured by status with their ids, the fitted row line and
  the goals sent;
* the time per mission stage: seconds spent while each leaf was the running one
  (leaves only: a composite or decorator is never a stage);
* anything the caller adds in ``extra`` (run result, simulator score ...), as one
  table of rounded values.

Vines and the path, goals and row line have the dashboard's colours
(:data:`vinum_bt.types.VIEW_COLOURS`).

:func:`build_report` returns the numbers as a JSON-able dict; :func:`write_report`
writes the HTML page (and the JSON next to it when asked).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import statistics
from collections import Counter
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vinum_bt import __version__
from vinum_bt.errors import Position, VinumError
from vinum_bt.events import Event, Fault, RunEnded, jsonable
from vinum_bt.trial import TrialState, describe_event, goal_pose
from vinum_bt.types import VIEW_COLOURS, VineStatus

__all__ = ["build_report", "write_report", "render_html"]

_STATUS_COLOUR = {status.value: VIEW_COLOURS[status.value] for status in VineStatus}  # the dashboard's colours
_MAX_DETECTIONS = 20000  # points drawn in the plot (a long trial sees many more)


def build_report(events: Iterable[Event], extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The report's numbers from a run's events (see the module docstring)."""
    state = TrialState(recent=1)
    detections: list[list[float]] = []
    goals: list[dict[str, float]] = []
    rows: list[dict[str, Any]] = []
    incomplete: list[str] = []
    faults: list[dict[str, Any]] = []
    for event in events:
        if isinstance(event, RunEnded):
            incomplete = list(event.incomplete)
        if isinstance(event, Fault):
            faults.append({"t": event.t, "text": describe_event(event), "source": event.source})
        frame = state.feed(event)
        if frame is None or frame["type"] != "tick":
            continue
        mission = frame["mission"]
        if len(detections) < _MAX_DETECTIONS:
            detections += [[d["x"], d["y"]] for d in mission.get("detections") or [] if isinstance(d, dict) and "x" in d]
        goal = goal_pose(mission.get("goal"))
        if goal is not None and (not goals or goals[-1] != goal):
            goals.append(goal)
        if isinstance(mission.get("row"), dict):
            rows = [mission["row"]]
    vines = [
        {
            "id": v["id"],
            "x": v.get("x"),
            "y": v.get("y"),
            "status": v.get("status", "pending"),
            "reason": v.get("reason", ""),
            "error_m": v.get("error_m"),
            "time_s": v.get("time_s", 0.0),
        }
        for v in state.vines
    ]
    errors = [v["error_m"] for v in vines if isinstance(v["error_m"], (int, float))]
    by_status = Counter(v["status"] for v in vines)
    elapsed = state.summary.get("elapsed_s", 0.0) if state.summary else 0.0
    stage_total = sum(state.stage_time.values())
    stages = [
        {"stage": name, "seconds": seconds, "share": seconds / stage_total if stage_total else 0.0} for name, seconds in sorted(state.stage_time.items(), key=lambda kv: -kv[1])
    ]
    tree = state.tree or {}
    report = {
        "vinum_bt": __version__,
        "tree": tree.get("tree_name", ""),
        "source": tree.get("source", ""),
        "status": state.status,
        "incomplete": incomplete,
        "ticks": state.seq,
        "duration_s": elapsed,
        "summary": {
            "vines": len(vines),
            "pruned": by_status.get("pruned", 0),
            "skipped": by_status.get("skipped", 0),
            "failed": by_status.get("failed", 0),
            "suspected_missing": by_status.get("suspected_missing", 0),
            "reached": by_status.get("reached", 0),
            "pending": by_status.get("pending", 0),
            "arrival_error_n": len(errors),
            "arrival_error_mean_m": statistics.fmean(errors) if errors else None,
            "arrival_error_std_m": statistics.pstdev(errors) if errors else None,
            "arrival_error_max_m": max(errors) if errors else None,
            "distance_m": state.distance_m,
            "mission_events": len(state.events),
            "faults": len(faults),
        },
        "vines": vines,
        "stages": stages,
        "event_counts": dict(Counter(e["name"] for e in state.events)),
        "faults": faults,
        "plot": {"path": state.path, "detections": detections, "goals": goals, "row": rows[0] if rows else None},
        "extra": jsonable(extra or {}),
    }
    return report


def _plot_png(report: dict[str, Any]) -> bytes:
    """The top-down plot of the run as PNG bytes."""
    plot = report["plot"]
    fig = Figure(figsize=(9.0, 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    xs: list[float] = []
    ys: list[float] = []
    if plot["detections"]:
        dx, dy = zip(*plot["detections"])
        ax.scatter(dx, dy, s=4, c=VIEW_COLOURS["detection"], alpha=0.5, linewidths=0, label="detections", zorder=1)
        xs += dx
        ys += dy
    if plot["path"]:
        px, py = zip(*plot["path"])
        ax.plot(px, py, color=VIEW_COLOURS["path"], lw=1.8, label="robot path", zorder=2)
        ax.plot(px[-1:], py[-1:], marker="o", color=VIEW_COLOURS["path"], markeredgecolor="#263238", ms=6, zorder=5)
        xs += px
        ys += py
    if plot["goals"]:
        ax.scatter([g["x"] for g in plot["goals"]], [g["y"] for g in plot["goals"]], marker="x", s=40, c=VIEW_COLOURS["goal"], label="goals", zorder=3)
    for status, colour in _STATUS_COLOUR.items():
        group = [v for v in report["vines"] if v["status"] == status and v["x"] is not None]
        if group:
            ax.scatter([v["x"] for v in group], [v["y"] for v in group], s=90, c=colour, edgecolors="#263238", linewidths=1.0, label=status, zorder=4)
            xs += [v["x"] for v in group]
            ys += [v["y"] for v in group]
    for vine in report["vines"]:
        if vine["x"] is not None:
            ax.annotate(f"#{vine['id']}", (vine["x"], vine["y"]), textcoords="offset points", xytext=(0, 9), ha="center", fontsize=8)
    row = plot["row"]
    if row and xs:
        (x0, y0), (ux, uy) = row["point"], row["direction"]
        reach = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
        along = [(x - x0) * ux + (y - y0) * uy for x, y in zip(xs, ys)]
        lo, hi = min(along) - 0.1 * reach, max(along) + 0.1 * reach
        ax.plot([x0 + ux * lo, x0 + ux * hi], [y0 + uy * lo, y0 + uy * hi], ls="--", color=VIEW_COLOURS["row"], lw=1.5, label="row line", zorder=1)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, map)")
    ax.set_ylabel("y (m, map)")
    ax.grid(True, color="#eceff1")
    if xs:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    else:
        ax.text(0.5, 0.5, "no positions were shown during this run", ha="center", va="center", transform=ax.transAxes, color="#78909c")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def _num(value: Any, scale: float = 1.0, digits: int = 1, unit: str = "") -> str:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        return "–"
    return f"{value * scale:.{digits}f}{unit}"


def _brief(value: Any) -> str:
    """One cell of the run table: numbers rounded, short lists inline, long ones counted."""
    if isinstance(value, bool) or value is None:
        return "–" if value is None else str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else "–"
    if isinstance(value, list):
        if all(isinstance(v, (int, float, str)) and not isinstance(v, bool) for v in value) and len(value) <= 6:
            return ", ".join(_brief(v) for v in value) or "none"
        return f"{len(value)} entries"
    return str(value)


def _run_rows(value: Any, prefix: str = "") -> list[tuple[str, str]]:
    """The run's facts as (name, value) rows: nested mappings flattened to ``a · b`` names."""
    rows: list[tuple[str, str]] = []
    for key, item in value.items():
        name = f"{prefix}{str(key).replace('_', ' ')}"
        if isinstance(item, dict) and item:
            rows += _run_rows(item, f"{name} · ")
        else:
            rows.append((name, _brief(item)))
    return rows


def _run_html(extra: dict[str, Any]) -> str:
    """The run section: one two-column table, each value rounded and short."""
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in _run_rows(extra))
    return f"<table class='kv'>{rows}</table>"


def render_html(report: dict[str, Any]) -> str:
    """The report as one self-contained HTML page (the plot is embedded)."""
    s = report["summary"]
    esc = html.escape
    png = base64.b64encode(_plot_png(report)).decode("ascii")
    status = report["status"]
    incomplete_html = "".join(f"<p class='incomplete'>{esc(line)}</p>" for line in report["incomplete"])
    cards = [
        ("vines", str(s["vines"])),
        ("pruned", str(s["pruned"])),
        ("skipped", str(s["skipped"])),
        ("failed", str(s["failed"])),
        ("suspected missing", str(s["suspected_missing"])),
        ("arrival error (mean ± std)", f"{_num(s['arrival_error_mean_m'], 100)} ± {_num(s['arrival_error_std_m'], 100)} cm"),
        ("max arrival error", _num(s["arrival_error_max_m"], 100, unit=" cm")),
        ("mission time", _num(report["duration_s"], unit=" s")),
        ("walked", _num(s["distance_m"], unit=" m")),
    ]
    card_html = "".join(f"<div class='card'><b>{esc(v)}</b><span>{esc(k)}</span></div>" for k, v in cards)
    vine_rows = (
        "".join(
            f"<tr><td>#{v['id']}</td><td><span class='st {esc(str(v['status']))}'>{esc(str(v['status']))}</span></td>"
            f"<td>{esc(str(v['reason'] or ''))}</td><td class='n'>{_num(v['error_m'], 100, 1)}</td>"
            f"<td class='n'>{_num(v['time_s'])}</td><td class='n'>{_num(v['x'], digits=2)}, {_num(v['y'], digits=2)}</td></tr>"
            for v in report["vines"]
        )
        or "<tr><td colspan='6' class='muted'>no vines were confirmed</td></tr>"
    )
    stage_rows = (
        "".join(
            f"<tr><td>{esc(st['stage'])}</td><td class='n'>{st['seconds']:.1f}</td>"
            f"<td><div class='bar'><i style='width:{100 * st['share']:.1f}%'></i></div></td><td class='n'>{100 * st['share']:.0f} %</td></tr>"
            for st in report["stages"]
        )
        or "<tr><td colspan='4' class='muted'>no leaf was ever running</td></tr>"
    )
    fault_html = "".join(f"<li><b>{e['t']:.1f} s</b> {esc(e['text'])}</li>" for e in report["faults"])
    events_html = ", ".join(f"{esc(k)} × {v}" for k, v in sorted(report["event_counts"].items())) or "none"
    extra_html = _run_html(report["extra"]) if report["extra"] else "<p class='muted'>nothing else was recorded</p>"
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>vinum report · {esc(report["tree"])}</title>
<style>
body {{ font-family: "Segoe UI", "Helvetica Neue", Arial, sans-serif; margin: 0; color: #263238; background: #f5f7f8; }}
main {{ max-width: 1100px; margin: 0 auto; padding: 24px; }}
h1 {{ margin: 0 0 4px; font-size: 26px; }} h2 {{ margin: 28px 0 10px; font-size: 17px; color: #37474f; }}
.sub {{ color: #607d8b; margin-bottom: 18px; }}
.status {{ display: inline-block; padding: 2px 10px; border-radius: 12px; font-size: 14px; font-weight: 700; margin-left: 10px; vertical-align: middle; }}
.status.SUCCESS {{ background: #e8f5e9; color: #2e7d32; }} .status.FAILURE {{ background: #ffebee; color: #c62828; }}
.status.RUNNING, .status.INVALID {{ background: #fff8e1; color: #8d6e00; }}
.cards {{ display: grid; grid-template-columns: repeat(4, 1fr); gap: 10px; }}
.card {{ background: #fff; border-radius: 8px; padding: 12px; box-shadow: 0 1px 2px rgba(0,0,0,.08); }}
.card b {{ display: block; font-size: 22px; }} .card span {{ color: #78909c; font-size: 12px; }}
img {{ width: 100%; background: #fff; border-radius: 8px; box-shadow: 0 1px 2px rgba(0,0,0,.08); }}
table {{ border-collapse: collapse; width: 100%; background: #fff; border-radius: 8px; overflow: hidden; box-shadow: 0 1px 2px rgba(0,0,0,.08); }}
th, td {{ padding: 6px 10px; text-align: left; border-bottom: 1px solid #eceff1; font-size: 14px; vertical-align: top; }}
th {{ background: #eceff1; font-weight: 600; }} td.n {{ text-align: right; font-variant-numeric: tabular-nums; }}
table.kv th {{ width: 34%; background: #f5f7f8; font-weight: 500; }} table.kv td {{ word-break: break-word; font-variant-numeric: tabular-nums; }}
.st {{ padding: 1px 8px; border-radius: 10px; font-size: 12px; font-weight: 600; color: #1b2329; }}
{"".join(f".st.{k} {{ background: {c}; }}" for k, c in _STATUS_COLOUR.items())}
.bar {{ background: #eceff1; border-radius: 4px; height: 12px; width: 100%; min-width: 120px; }}
.bar i {{ display: block; height: 100%; background: #7e57c2; border-radius: 4px; }}
.incomplete {{ background: #fff3e0; color: #bf360c; font-weight: 700; padding: 8px 12px; border-radius: 8px; }}
.muted {{ color: #90a4ae; }} ul {{ padding-left: 18px; }}
footer {{ color: #90a4ae; font-size: 12px; margin-top: 30px; }}
</style></head><body><main>
<h1>{esc(report["tree"] or "trial")}<span class="status {esc(status)}">{esc(status)}</span></h1>
<div class="sub">{esc(report["source"])} · {report["ticks"]} ticks · {_num(report["duration_s"])} s mission time</div>
{incomplete_html}<div class="cards">{card_html}</div>
<h2>Top-down view</h2>
<img alt="top-down plot of the run" src="data:image/png;base64,{png}">
<h2>Vines</h2>
<table><tr><th>vine</th><th>status</th><th>reason</th><th class="n">arrival error (cm)</th><th class="n">time spent (s)</th><th class="n">position (m)</th></tr>{vine_rows}</table>
<h2>Time per mission stage</h2>
<table><tr><th>running leaf</th><th class="n">seconds</th><th>share</th><th class="n"></th></tr>{stage_rows}</table>
<h2>Events</h2>
<p>{events_html}</p>
{f"<h2>Faults</h2><ul>{fault_html}</ul>" if fault_html else ""}
<h2>Run</h2>
{extra_html}
<footer>vinum_bt {esc(report["vinum_bt"])} · built from the run's event stream</footer>
</main></body></html>
"""


def write_report(
    events: Iterable[Event],
    out_html: Path,
    out_json: Path | None = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write the HTML report (and its numbers as JSON when ``out_json`` is given)."""
    report = build_report(events, extra)
    out_html = Path(out_html)
    try:
        out_html.parent.mkdir(parents=True, exist_ok=True)
        out_html.write_text(render_html(report), encoding="utf-8")
        if out_json is not None:
            numbers = {k: v for k, v in report.items() if k != "plot"}  # the plot's raw points stay out
            Path(out_json).write_text(json.dumps(numbers, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as exc:
        raise VinumError(f"cannot write the report: {exc.strerror or exc}", where=Position(str(exc.filename or out_html)), hint="choose a writable -o path") from exc
    return report
