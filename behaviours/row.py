"""Fitting the row line through the confirmed vines, and updating it as more are confirmed.

``FitRow`` calls :func:`vinum_bt.geometry.rowfit.fit_row`. Wire its ``previous`` input
and its ``row`` output to the same key: the first fit (no previous row) runs the chosen
method - the paper's determinant test and A/B/C rule, or RANSAC + total least squares
for both sides of the row - and every later fit updates that row from the trunks near
it, keeping the direction of travel. Viewers get the whole fit (both sides and the
centre line) under ``row_sides`` and the working line under ``row``; a ``row_fitted``
event reports each fit.
"""

from __future__ import annotations

import enum

from py_trees.common import Status
from py_trees.ports import PortInformation

from behaviours.base import MissionLeaf
from vinum_bt.geometry.rowfit import ROW_METHODS, ROW_SIDES, fit_row
from vinum_bt.types import RowLine, VineTrack

__all__ = ["FitRow", "RowMethod", "RowSideChoice"]

RowMethod = enum.StrEnum("RowMethod", list(ROW_METHODS))
"""The row-fit methods a tree may name (those of :func:`vinum_bt.geometry.rowfit.fit_row`)."""
RowSideChoice = enum.StrEnum("RowSideChoice", [*ROW_SIDES, "arm"])
"""Which line the initial fit takes: the fit's own sides, or ``arm`` (the profile's arm side)."""


class FitRow(MissionLeaf):
    """Fit (or update) the working row line; FAILURE when no line holds enough vines."""

    INPUT_PORTS = {
        "tracks": PortInformation(list[VineTrack], description="the confirmed vines"),
        "previous": PortInformation(RowLine, required=False, description="the row fitted so far (wire to the same key as row); absent on the first fit"),
        "method": PortInformation(RowMethod, description="initial fit: determinant (the paper's eq. 2 + A/B/C rule) or ransac (robust, both sides)", default_value=RowMethod.determinant),
        "epsilon": PortInformation(float, description="determinant test: |det| <= epsilon (m^2) counts a trunk as collinear", default_value=0.1),
        "min_points": PortInformation(int, description="vines a line must hold to count as a row", default_value=3),
        "ransac_threshold": PortInformation(float, description="RANSAC: inlier distance from the line (metres)", default_value=0.15),
        "ransac_iterations": PortInformation(int, description="RANSAC: hypotheses drawn per line", default_value=200),
        "band": PortInformation(float, description="update: vines within this distance (metres) of the previous line refine it", default_value=0.4),
        "seed": PortInformation(int, description="RANSAC random seed (fits are deterministic for a seed)", default_value=0),
        "side": PortInformation(RowSideChoice, description="initial fit: the nearest line, or the nearest on the robot's left / right; arm: on the robot profile's arm side", default_value=RowSideChoice.nearest),
    }
    OUTPUT_PORTS = {
        "row": PortInformation(RowLine, description="the working row line: first trunk, direction of travel, side, inlier ids"),
    }

    def update(self) -> Status:
        method = str(self.get_input("method"))
        side = str(self.get_input("side"))
        if side == "arm":
            side = self.context.robot.profile.arm_side
        previous = self.get_input("previous") if self.blackboard_client.exists("previous") else None
        tracks = self.get_input("tracks")
        fit = fit_row(
            tracks,
            self.context.robot.base_pose(),
            method=method,
            epsilon=float(self.get_input("epsilon")),
            min_points=int(self.get_input("min_points")),
            ransac_threshold=float(self.get_input("ransac_threshold")),
            ransac_iterations=int(self.get_input("ransac_iterations")),
            seed=int(self.get_input("seed")),
            previous=previous,
            band=float(self.get_input("band")),
            side=side,
        )
        if fit is None:
            self.feedback_message = f"no row line through {len(tracks)} vine(s)" + ("" if side == "nearest" else f" on the {side}")
            return Status.FAILURE
        row = fit.working
        self._set_output("row", row)
        self.context.show("row", row)
        self.context.show("row_sides", fit)
        self.emit(
            "row_fitted",
            method=row.method,
            point=row.point,
            direction=row.direction,
            heading=fit.heading,
            side=row.side,
            inliers=list(row.inlier_ids),
            residual=row.residual,
            sides=len(fit.lines),
            updated=previous is not None,
        )
        self.feedback_message = f"{row.method}: {len(row.inlier_ids)} vines, residual {row.residual:.3f} m"
        return Status.SUCCESS
