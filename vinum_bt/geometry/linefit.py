"""Total least squares lines and the vector helpers shared by every row fit.

A row line is a point and a unit direction. Total least squares (orthogonal
regression) is the line minimising the sum of squared *perpendicular* distances, the
right error for trunks whose position error has no preferred axis: the line passes
through the centroid along the principal eigenvector of the 2 x 2 scatter matrix.
Ordinary least squares (regressing y on x) would break down for a row that runs
along the map's y axis.
"""

from __future__ import annotations

import math

import numpy as np

from vinum_bt.types import RowSide

__all__ = ["tls_line", "perpendicular_distances", "along", "side_of", "orient"]


def tls_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Fit a line to ``points`` (N x 2, N >= 2) by total least squares.

    Returns ``(centroid, unit_direction, rms_residual)``; the direction's sign is
    arbitrary (use :func:`orient`).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"need at least two 2-D points, got shape {pts.shape}")
    centroid = pts.mean(axis=0)
    centred = pts - centroid
    scatter = centred.T @ centred
    eigvals, eigvecs = np.linalg.eigh(scatter)  # ascending eigenvalues
    direction = eigvecs[:, 1]
    residual = math.sqrt(max(float(eigvals[0]), 0.0) / len(pts))
    return centroid, direction / np.linalg.norm(direction), residual


def perpendicular_distances(points: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Unsigned distance of each of ``points`` from the line ``point + t * direction`` (unit)."""
    rel = np.asarray(points, dtype=float) - point
    return np.abs(rel[:, 0] * direction[1] - rel[:, 1] * direction[0])


def along(points: np.ndarray, point: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Signed coordinate of each of ``points`` along the line (metres from ``point``)."""
    return (np.asarray(points, dtype=float) - point) @ direction


def side_of(query: tuple[float, float] | np.ndarray, point: np.ndarray, direction: np.ndarray) -> RowSide:
    """Which side of the query the line is on, for someone at ``query`` walking along ``direction``.

    ``RowSide.LEFT`` when the line lies to the walker's left, ``RowSide.RIGHT`` otherwise.
    """
    rel = np.asarray(point, dtype=float) - np.asarray(query, dtype=float)
    cross = direction[0] * rel[1] - direction[1] * rel[0]
    return RowSide.LEFT if cross > 0 else RowSide.RIGHT


def orient(direction: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``direction`` or its opposite, whichever points the same way as ``reference``."""
    return -direction if float(np.dot(direction, reference)) < 0 else direction
