"""Fitting the row line through the confirmed vines, and updating it as more are confirmed.

``FitRow`` calls :func:`vinum_bt.geometry.rowfit.fit_row`. Wire its ``previous`` input
and its ``row`` output to the same key: the first fit (no previous row) runs the chosen
method - the paper's determinant test and A/B/C rule, or RANSAC + total least squares
for both sides of the row - and every later fit updates that row from the trunks near
it, keeping the direction of travel. Viewers get the whole fit (both sides and the
centre line) under ``row_sides`` and the working line under ``row``; a ``row_fitted``
event reports each fit.

Layout knowledge (:class:`~vinum_bt.geometry.rowfit.RowPrior`): the row runs within
``heading_tolerance`` radians of ``row_heading`` relative to the robot's heading at
the first fit (0: the robot starts facing down the row, as the paper's does), and
every update stays within it of the robot's direction of travel; with ``spacing`` the
row's trunks keep that spacing. A line across the row or a line of stakes at another
spacing is never fitted as the row: RANSAC searches on among the lines that agree.
Without a spacing, a line of stakes nearer the robot than the row is still not worked:
RANSAC takes a second line as the row's other side only across an alley of
``min_alley`` (by default the profile's ``offset_d`` plus half its body width).
"""

from __future__ import annotations

import enum
import math

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.events import RowFitted, RowRejected
from vinum_bt.geometry.rowfit import RowFit, RowPrior, fit_row
from vinum_bt.types import RowLine, VineTrack
from vinum_bt.validate import Range

__all__ = ["FitRow", "RowMethod", "RowSideChoice"]


class RowMethod(enum.StrEnum):
    """The row-fit methods a tree may name (``ROW_METHODS`` of :func:`vinum_bt.geometry.rowfit.fit_row`)."""

    determinant = "determinant"
    ransac = "ransac"


class RowSideChoice(enum.StrEnum):
    """Which line the initial fit takes: the fit's own ``ROW_SIDES``, or ``arm`` (the profile's arm side)."""

    nearest = "nearest"
    left = "left"
    right = "right"
    arm = "arm"


class FitRow(MissionLeaf):
    """Fit (or update) the working row line; FAILURE when no line holds enough vines."""

    INPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines"),
        "previous": PortInformation(RowLine, required=False, description="the row fitted so far (wire to the same key as row); absent on the first fit"),
        "method": PortInformation(
            RowMethod, description="initial fit: determinant (the paper's eq. 2 + A/B/C rule) or ransac (robust, both sides)", default_value=RowMethod.determinant
        ),
        "epsilon": PortInformation(float, description="determinant test: |det| <= epsilon (m^2) counts a trunk as collinear", default_value=0.1),
        "min_points": PortInformation(int, description="vines a line must hold to count as a row", default_value=3),
        "ransac_threshold": PortInformation(float, description="RANSAC: inlier distance from the line (metres)", default_value=0.15),
        "ransac_iterations": PortInformation(int, description="RANSAC: hypotheses drawn per line", default_value=200),
        "band": PortInformation(float, description="update: vines within this distance (metres) of the previous line refine it", default_value=0.4),
        "window": PortInformation(
            float,
            description="update: only those within this distance (metres) along the row of the robot refine it, so a curved row is followed by its local tangent; 0: the whole row",
            default_value=0.0,
        ),
        "seed": PortInformation(int, description="RANSAC random seed (fits are deterministic for a seed)", default_value=0),
        "row_heading": PortInformation(float, description="the row's heading (rad) relative to the robot's at the first fit (0: facing down the row)", default_value=0.0),
        "heading_tolerance": PortInformation(
            float, description="fits further than this (rad) off the row heading, or later off the direction of travel, are rejected; pi/2 accepts any", default_value=0.6
        ),
        "spacing": PortInformation(float, description="the row's vine spacing (m) when known: a line whose trunks do not keep it is not the row; 0 unknown", default_value=0.0),
        "min_alley": PortInformation(
            float,
            description="ransac: a second line whose vines stand nearer than this (metres) to the first is not the row's other side; < 0 uses the robot profile's alley width (offset_d plus half its body width), 0 accepts any",
            default_value=-1.0,
        ),
        "side": PortInformation(
            RowSideChoice,
            description="initial fit: the nearest line, or the nearest on the robot's left / right; arm: on the robot profile's arm side",
            default_value=RowSideChoice.nearest,
        ),
    }
    OUTPUT_PORTS = {
        "row": PortInformation(RowLine, description="the working row line: first trunk, direction of travel, side, inlier ids"),
    }
    PORT_RANGES = {
        "window": Range(0.0, 1000.0),
        "row_heading": Range(-math.pi, math.pi),
        "heading_tolerance": Range(0.0, 1.6, positive=True),
        "spacing": Range(0.0, 20.0),
        "min_alley": Range(-1.0, 20.0),
    }

    def update(self) -> Status:
        method = str(self.get_input("method"))
        side = str(self.get_input("side"))
        if side == "arm":
            side = self.context.robot.profile.arm_side
        previous = self.optional_input("previous")
        tracks = self.get_input("tracks")
        pose = self.context.robot.base_pose()
        heading = pose.yaw + (0.0 if previous is not None else float(self.get_input("row_heading")))
        tolerance = float(self.get_input("heading_tolerance"))
        prior = RowPrior(heading, max_angle=tolerance, spacing=float(self.get_input("spacing"))) if tolerance < math.pi / 2 else None
        min_alley = float(self.get_input("min_alley"))
        if min_alley < 0:
            min_alley = self.context.robot.profile.alley_width

        def fit(with_prior: RowPrior | None) -> RowFit | None:
            return fit_row(
                tracks,
                pose,
                method=method,
                epsilon=float(self.get_input("epsilon")),
                min_points=int(self.get_input("min_points")),
                ransac_threshold=float(self.get_input("ransac_threshold")),
                ransac_iterations=int(self.get_input("ransac_iterations")),
                seed=int(self.get_input("seed")),
                previous=previous,
                band=float(self.get_input("band")),
                window=float(self.get_input("window")),
                side=side,
                prior=with_prior,
                min_alley=min_alley,
            )

        found = fit(prior)
        if found is None:
            self.feedback_message = f"no row line through {len(tracks)} vine(s)" + ("" if side == "nearest" else f" on the {side}")
            rejected = fit(None) if prior is not None else None
            if prior is not None and rejected is not None:
                self.feedback_message = (
                    f"row line at heading {rejected.heading:.2f} rad through {len(rejected.working.inlier_ids)} vine(s) rejected: "
                    f"the row runs within {tolerance:.2f} rad of {heading:.2f} rad" + (f" with vines {prior.spacing:g} m apart" if prior.spacing > 0 else "")
                )
                self.emit(RowRejected(heading=rejected.heading, expected=heading, tolerance=tolerance, spacing=prior.spacing, inliers=list(rejected.working.inlier_ids)))
            return Status.FAILURE
        row = found.working
        self._set_output("row", row)
        self.context.show("row", row)
        self.context.show("row_sides", found)
        self.emit(
            RowFitted(
                method=row.method,
                point=row.point,
                direction=row.direction,
                heading=found.heading,
                side=row.side,
                inliers=list(row.inlier_ids),
                residual=row.residual,
                sides=len(found.lines),
                updated=previous is not None,
            )
        )
        self.feedback_message = f"{row.method}: {len(row.inlier_ids)} vines, residual {row.residual:.3f} m"
        return Status.SUCCESS
