"""Ground-truth scoring of a simulated mission: the paper's arrival error, per vine.

When the mission reaches a vine (its ``reached`` event, :meth:`SimRobot.attach
<vinum_bt.robot.sim.robot.SimRobot.attach>`) the simulator hands :meth:`Scoring.arrive`
the robot's *true* pose: inspection trees and ``dwell`` (no ``prune()``) are scored
too. A ``prune()`` marks the vine reached for that request as pruned
(:meth:`Scoring.prune`); a prune with no arrival before it (a tree that never marks
vines reached) is scored then, and a prune sent again for the same vine (the hold gate
restarts a held cycle) is not scored twice. The arm base is then truly at
``true_pose ∘ arm_mount``; where it should be, for an object ``o``, is
``o + d * n`` with ``n`` the true row normal at ``o`` on the robot's side and ``d``
the profile's approach offset (the paper's measure: arm base to the desired point
beside the trunk).

The arrival is matched first by **where the arm truly is**: when the true arm base
stands within ``beside_radius`` (a quarter of the vine spacing) of an object's ideal
arm-base point, that object is the one worked on - unambiguously, as the next
object's ideal point is at least three times farther. The trunk position in the
request is in the robot's *believed* map frame, off by the odometry drift (tens of
centimetres by a row's end), so matching on it alone would score a well-reached vine
as a false one. An arm base beside no object is a bad arrival, and it is scored, as
the paper measures it, against the vine the mission asked for: the object nearest
the requested trunk position within ``match_radius`` (half the vine spacing). Only
objects on the arm's side of the body count (the arm cannot work on a trunk behind
its back). A true vine (or lab ball) is scored with the arm base's distance to its
ideal point and the heading error against the row; a clutter stake, or no object
found either way, counts as a false vine approached. At the end
:meth:`Scoring.report` lists vines skipped (never reached), visited twice, and pruned:
"visited" means reached, "pruned" means the arm was started on it.

Vines are named for people as the mission names them: by **number along the row**,
#1 the first vine of row 0 (a layout target's ``id + 1``; targets are numbered along
row 0 first, then row 1). The mission's clustering filter numbers the vines it
confirms the same way (:mod:`vinum_bt.geometry.clustering`, choice 5), so the
score's "skipped 2, 4" are the vines the mission's report shows as #2 and #4. An
:class:`Arrival` keeps both: ``requested_id`` (the mission's number) and ``vine_id``
(the simulator's 0-based id; :attr:`Arrival.vine_number` is its number).

:class:`ScoreReport` prints as a table (:meth:`ScoreReport.table`), serialises with
:meth:`ScoreReport.to_dict` and writes ``score.json`` and a top-down ``score.png``
(:meth:`ScoreReport.write`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vinum_bt.robot.interface import PruneRequest
from vinum_bt.robot.sim.layout import Layout, Placed
from vinum_bt.types import ARM_SIDES, VIEW_COLOURS, Pose2D, RowLine, RowSide, VineTrack, wrap_angle

__all__ = ["Arrival", "Scoring", "ScoreReport"]


@dataclass(frozen=True)
class Arrival:
    """One scored arrival (a prune() call).

    ``vine_id`` is the true vine's simulator id (-1 for a false vine), ``vine_number`` its
    number along the row (None for a false vine); ``requested_id`` the number the
    mission asked to prune; ``error_m`` the arm-base distance to where it should be;
    ``heading_error_rad`` the base's yaw against the row direction.
    """

    stamp: float
    requested_id: int
    vine_id: int
    kind: str
    error_m: float
    heading_error_rad: float
    true_pose: Pose2D
    believed_pose: Pose2D
    arm_base: tuple[float, float]
    desired: tuple[float, float]

    @property
    def false_vine(self) -> bool:
        return self.vine_id < 0

    @property
    def vine_number(self) -> int | None:
        """The true vine's number along the row (what people read), None for a false vine."""
        return None if self.false_vine else self.vine_id + 1

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["vine_number"] = self.vine_number
        data["false_vine"] = self.false_vine
        return data


@dataclass
class ScoreReport:
    """The end-of-run score: arrival errors, coverage, and the data of the top-down plot."""

    scenario: str
    profile: str
    arrivals: list[Arrival]
    total_vines: int
    skipped: list[int]  # vine numbers along the row (simulator id + 1), like the mission's
    visited_twice: list[int]  # vine numbers along the row
    duration: float
    pruned_ids: list[int] = field(default_factory=list)
    vines: list[tuple[float, float]] = field(default_factory=list)
    clutter: list[tuple[float, float]] = field(default_factory=list)
    goals: list[tuple[float, float, float]] = field(default_factory=list)
    true_path: list[tuple[float, float]] = field(default_factory=list)
    believed_path: list[tuple[float, float]] = field(default_factory=list)

    @property
    def errors_m(self) -> list[float]:
        """Arrival errors at true vines (first visit of each), metres."""
        seen: set[int] = set()
        out = []
        for a in self.arrivals:
            if not a.false_vine and a.vine_id not in seen:
                seen.add(a.vine_id)
                out.append(a.error_m)
        return out

    @property
    def visited(self) -> int:
        return self.total_vines - len(self.skipped)

    @property
    def pruned(self) -> int:
        """True vines the arm was started on."""
        return len(self.pruned_ids)

    @property
    def false_vines(self) -> int:
        return sum(1 for a in self.arrivals if a.false_vine)

    def stats(self) -> dict[str, float]:
        """Mean, std and max arrival error in metres (NaN with no arrival)."""
        e = np.asarray(self.errors_m, float)
        if e.size == 0:
            return {"mean_m": math.nan, "std_m": math.nan, "max_m": math.nan}
        return {"mean_m": float(e.mean()), "std_m": float(e.std()), "max_m": float(e.max())}

    def to_dict(self) -> dict[str, Any]:
        heading = [abs(a.heading_error_rad) for a in self.arrivals if not a.false_vine]
        return {
            "scenario": self.scenario,
            "profile": self.profile,
            **self.stats(),
            "mean_heading_error_rad": float(np.mean(heading)) if heading else None,
            "visited": self.visited,
            "pruned": self.pruned,
            "total_vines": self.total_vines,
            "skipped": list(self.skipped),
            "visited_twice": list(self.visited_twice),
            "false_vines": self.false_vines,
            "duration_s": self.duration,
            "arrivals": [a.to_dict() for a in self.arrivals],
        }

    def table(self) -> str:
        """A plain-text table of the score, for the terminal."""
        s = self.stats()

        def cm(v: float) -> str:
            return "-" if math.isnan(v) else f"{100 * v:.1f} cm"

        rows = [
            ("scenario / profile", f"{self.scenario} / {self.profile}"),
            ("arrival error mean", cm(s["mean_m"])),
            ("arrival error std", cm(s["std_m"])),
            ("arrival error max", cm(s["max_m"])),
            ("vines visited", f"{self.visited}/{self.total_vines}"),
            ("vines pruned", f"{self.pruned}/{self.total_vines}"),
            ("skipped", ", ".join(map(str, self.skipped)) or "none"),
            ("visited twice", ", ".join(map(str, self.visited_twice)) or "none"),
            ("false vines approached", str(self.false_vines)),
            ("duration", f"{self.duration:.1f} s (sim)"),
        ]
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k.ljust(width)}  {v}" for k, v in rows)

    def write(self, outdir: str | Path, *, tracks: Iterable[VineTrack] = (), row: RowLine | None = None) -> tuple[Path, Path]:
        """Write ``score.json`` and the top-down ``score.png`` into ``outdir``; returns both paths."""
        out = Path(outdir)
        out.mkdir(parents=True, exist_ok=True)
        js = out / "score.json"
        from vinum_bt.events import jsonable

        js.write_text(json.dumps(jsonable(self.to_dict()), indent=2))
        png = out / "score.png"
        self.plot(png, tracks=list(tracks), row=row)
        return js, png

    def vine_status(self) -> list[str]:
        """Each true vine's outcome, in row order: ``pruned``, ``reached`` (visited, arm never started) or ``skipped`` (never reached)."""
        skipped = set(self.skipped)
        pruned = set(self.pruned_ids)
        return ["skipped" if i + 1 in skipped else "pruned" if i in pruned else "reached" for i in range(len(self.vines))]

    def plot(self, path: str | Path, *, tracks: Sequence[VineTrack] = (), row: RowLine | None = None) -> None:
        """Write the top-down PNG of :meth:`figure` to ``path``."""
        import matplotlib.pyplot as plt

        fig = self.figure(tracks=tracks, row=row)
        fig.savefig(path)
        plt.close(fig)

    def figure(self, *, tracks: Sequence[VineTrack] = (), row: RowLine | None = None) -> Any:
        """The top-down plot (a matplotlib Figure): true vines, tracks, row line, goals, arrivals, true and believed paths.

        Every true vine is labelled once, at the vine, with its number along the row (the
        report's and the dashboard's) and its outcome: the arrival error of its first
        visit, or "missed" for a vine never reached; the vine's dot has the colour of that
        outcome. An arrival at no true vine is labelled "false vine" at its arm base.
        """
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(10, 5), dpi=110)
        if self.vines:
            v = np.asarray(self.vines)
            status = self.vine_status()
            ax.scatter(v[:, 0], v[:, 1], s=60, c=[VIEW_COLOURS[st] for st in status], edgecolors="#6e4b28", linewidths=1.2, marker="o", label="true vines", zorder=3)
            first_error: dict[int, float] = {}
            for visit in self.arrivals:
                if not visit.false_vine:
                    first_error.setdefault(visit.vine_id, visit.error_m)
            for i, ((x, y), st) in enumerate(zip(self.vines, status)):
                outcome = "missed" if st == "skipped" else f"{100 * first_error[i]:.1f} cm"  # a vine not skipped was reached
                ax.annotate(f"#{i + 1}  {outcome}", (x, y), textcoords="offset points", xytext=(0, -16), ha="center", fontsize=8, zorder=7)
        if self.clutter:
            c = np.asarray(self.clutter)
            ax.scatter(c[:, 0], c[:, 1], s=40, c="#a07040", marker="x", label="clutter", zorder=3)
        if tracks:
            t = np.asarray([(tr.x, tr.y) for tr in tracks])
            ax.scatter(t[:, 0], t[:, 1], s=90, facecolors="none", edgecolors=VIEW_COLOURS["reached"], label="confirmed tracks", zorder=4)
        if row is not None:
            (px, py), (dx, dy) = row.point, row.direction
            span = np.array([-20.0, 20.0])
            ax.plot(px + span * dx, py + span * dy, "--", c=VIEW_COLOURS["row"], lw=1.5, label="fitted row")
        for name, path_xy, style in (("true path", self.true_path, "-"), ("believed path", self.believed_path, ":")):
            if path_xy:
                p = np.asarray(path_xy)
                ax.plot(p[:, 0], p[:, 1], style, c="k", lw=1, label=name)
        if self.goals:
            g = np.asarray(self.goals)
            ax.scatter(g[:, 0], g[:, 1], s=40, c=VIEW_COLOURS["goal"], marker="x", label="goals (believed map)", zorder=5)
        if self.arrivals:
            a = np.asarray([a.arm_base for a in self.arrivals])
            d = np.asarray([a.desired for a in self.arrivals])
            ax.scatter(d[:, 0], d[:, 1], s=160, facecolors="none", edgecolors="#263238", linewidths=1.2, label="desired arm base", zorder=5)
            colours = [VIEW_COLOURS["failed"] if arrival.false_vine else VIEW_COLOURS["pruned"] for arrival in self.arrivals]
            ax.scatter(a[:, 0], a[:, 1], s=70, c=colours, edgecolors="#263238", linewidths=0.8, label="achieved arm base (red: a false vine)", zorder=6)
            for arrival in self.arrivals:
                if arrival.false_vine:
                    ax.annotate("false vine", arrival.arm_base, textcoords="offset points", xytext=(0, 10), ha="center", fontsize=8, zorder=7)
        s = self.stats()
        title = f"{self.scenario} / {self.profile}: {self.visited}/{self.total_vines} vines"
        if not math.isnan(s["mean_m"]):
            title += f", error {100 * s['mean_m']:.1f} ± {100 * s['std_m']:.1f} cm"
        ax.set_title(title)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="upper left", fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        return fig


class Scoring:
    """Collects arrivals against the true layout; callbacks see each scored arrival.

    ``beside_radius``: an arm base this close to an object's ideal arm-base point works
    on it; ``match_radius``: otherwise the object this close to the requested trunk
    position is the one meant (the simulator passes a quarter and half the vine
    spacing). ``arm_side`` (:class:`~vinum_bt.types.RowSide` left/right, the robot profile's) is the side of the body the
    arm works on; None accepts objects on either side.
    """

    def __init__(
        self,
        layout: Layout,
        offset_d: float,
        arm_mount: tuple[float, float],
        *,
        scenario: str = "",
        profile: str = "",
        match_radius: float = 0.4,
        beside_radius: float = 0.2,
        arm_side: RowSide | None = None,
    ) -> None:
        if arm_side is not None and arm_side not in ARM_SIDES:
            raise ValueError(f"arm_side must be 'left', 'right' or None, got {arm_side!r}")
        self.layout = layout
        self.offset_d = offset_d
        self.arm_mount = arm_mount
        self.scenario = scenario
        self.profile = profile
        self.match_radius = match_radius
        self.beside_radius = beside_radius
        self.arm_side = arm_side
        self.arrivals: list[Arrival] = []
        self.pruned_ids: set[int] = set()
        self.goals: list[tuple[float, float, float]] = []
        self.true_path: list[tuple[float, float]] = []
        self.believed_path: list[tuple[float, float]] = []
        self._callbacks: list[Callable[[Arrival], None]] = []

    def on_arrival(self, callback: Callable[[Arrival], None]) -> Callable[[], None]:
        """Call ``callback(arrival)`` on every scored arrival; returns an unsubscribe function."""
        self._callbacks.append(callback)
        return lambda: self._callbacks.remove(callback) if callback in self._callbacks else None

    def _desired(self, obj: Placed, arm: tuple[float, float]) -> tuple[float, float]:
        nx, ny = -obj.tangent[1], obj.tangent[0]
        if (arm[0] - obj.x) * nx + (arm[1] - obj.y) * ny < 0:
            nx, ny = -nx, -ny
        return (obj.x + self.offset_d * nx, obj.y + self.offset_d * ny)

    def _on_arm_side(self, obj: Placed, pose: Pose2D) -> bool:
        if self.arm_side is None:
            return True
        left = math.cos(pose.yaw) * (obj.y - pose.y) - math.sin(pose.yaw) * (obj.x - pose.x) > 0
        return left == (self.arm_side == RowSide.LEFT)

    def arrive(self, stamp: float, request: PruneRequest, true_pose: Pose2D, believed_pose: Pose2D) -> Arrival:
        """Score the robot standing at ``true_pose`` as the arm starts on ``request``.

        The object worked on is the one (on the arm's side) whose ideal arm-base point
        is within ``beside_radius`` of the true arm base, else the one nearest the
        requested trunk position within ``match_radius``; neither means the mission
        approached a vine that is not there.
        """
        arm = true_pose.transform_point(*self.arm_mount)
        objects = [o for o in (*self.layout.targets, *self.layout.stakes) if self._on_arm_side(o, true_pose)]
        scored = [(math.hypot(arm[0] - p[0], arm[1] - p[1]), o, p) for o in objects for p in [self._desired(o, arm)]]
        best = min(scored, key=lambda item: item[0], default=None)
        if best is not None and best[0] > self.beside_radius:
            gap, k = min(((math.hypot(o.x - request.x, o.y - request.y), k) for k, (_, o, _) in enumerate(scored)), key=lambda g: g[0])
            best = scored[k] if gap <= self.match_radius else None
        if best is None:
            arrival = Arrival(stamp, request.vine_id, -1, "none", math.nan, math.nan, true_pose, believed_pose, arm, (request.x, request.y))
        else:
            err, meant, desired = best
            tx, ty = meant.tangent
            if math.cos(true_pose.yaw) * tx + math.sin(true_pose.yaw) * ty < 0:
                tx, ty = -tx, -ty
            heading = wrap_angle(true_pose.yaw - math.atan2(ty, tx))
            vine_id = meant.id if meant.kind != "stake" else -1
            arrival = Arrival(stamp, request.vine_id, vine_id, meant.kind, err, heading, true_pose, believed_pose, arm, (float(desired[0]), float(desired[1])))
        self.arrivals.append(arrival)
        for callback in list(self._callbacks):
            callback(arrival)
        return arrival

    def prune(self, stamp: float, request: PruneRequest, true_pose: Pose2D, believed_pose: Pose2D) -> Arrival:
        """The arm starts on ``request``: mark the vine of its arrival pruned (scoring it now if it has none)."""
        arrival = next((a for a in reversed(self.arrivals) if a.requested_id == request.vine_id), None)
        if arrival is None:
            arrival = self.arrive(stamp, request, true_pose, believed_pose)
        if not arrival.false_vine:
            self.pruned_ids.add(arrival.vine_id)
        return arrival

    def report(self, duration: float) -> ScoreReport:
        """The score so far."""
        counts: dict[int, int] = {}
        for a in self.arrivals:
            if not a.false_vine:
                counts[a.vine_id] = counts.get(a.vine_id, 0) + 1
        ids = [t.id for t in self.layout.targets]
        number = {i: i + 1 for i in ids}  # simulator id -> number along the row
        return ScoreReport(
            scenario=self.scenario,
            profile=self.profile,
            arrivals=list(self.arrivals),
            total_vines=len(ids),
            skipped=[number[i] for i in ids if i not in counts],
            visited_twice=sorted(number[i] for i, n in counts.items() if n > 1),
            duration=duration,
            pruned_ids=sorted(self.pruned_ids),
            vines=[t.xy for t in self.layout.targets],
            clutter=[s.xy for s in self.layout.stakes],
            goals=list(self.goals),
            true_path=list(self.true_path),
            believed_path=list(self.believed_path),
        )
