"""Row priors: a line of clutter across the row or beside it never passes for the row, or the run says so.

Whole missions on short generated rows (5 vines, 0.8 m apart); each failed on the
main branch before the priors (exit 0 with 1/5 and 0/5 vines visited).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vinum_bt.geometry.row_gaps import spacing_agreement, suspected_missing
from vinum_bt.geometry.rowfit import RowPrior, fit_row
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.variants import write_variant
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D, RowLine, VineTrack

# a line of stakes across the row through its third vine (1.6, 0)
CROSS = {"rows": {"vines": 5}, "clutter": {"at": [[1.6, 0.45], [1.6, 0.9], [1.6, 1.35], [1.6, 1.8], [1.6, -0.45]]}}
# a line of stakes 0.5 m beside the row, between it and the robot, 1.1 m apart
STAKES = {"rows": {"vines": 5}, "clutter": {"at": [[-0.8, -0.5], [0.3, -0.5], [1.4, -0.5], [2.5, -0.5], [3.6, -0.5]]}}


def _mission(scenario, params: dict | None = None):
    robot = make_sim_robot(scenario, "hyqreal", seed=0)
    context = MissionContext(robot=robot)
    root = build_tree(load_tree("vineyard_row", params=params or {}), context)
    result = Runner(root, context, rate_hz=10.0, max_time=400.0).run()
    robot.close()
    return result, robot.score()


@pytest.mark.slow
def test_a_clutter_line_across_the_row_does_not_capture_the_fit(tmp_path):
    result, score = _mission(write_variant(tmp_path / "cross.yaml", "default_row", CROSS))
    assert result.reason == "success"
    assert score.visited == 5 and score.false_vines == 0


@pytest.mark.slow
def test_a_stake_line_beside_the_row_without_a_prior_ends_the_run_incomplete_not_successful(tmp_path):
    result, score = _mission(write_variant(tmp_path / "stakes.yaml", "default_row", STAKES))
    if score.visited < 5:  # the fit followed the stakes: the run must say so
        assert result.exit_code == 4
        assert any("beside the row was never visited" in line for line in result.incomplete)
    else:
        assert result.reason == "success" and score.false_vines == 0


@pytest.mark.slow
def test_with_the_spacing_known_a_stake_line_beside_the_row_is_not_the_row(tmp_path):
    result, score = _mission(write_variant(tmp_path / "stakes.yaml", "default_row", STAKES), {"row_spacing": 0.8})
    assert result.reason == "success" and result.exit_code == 0
    assert score.visited == 5 and score.false_vines == 0


def _tracks(points):
    return [VineTrack(id=k, x=x, y=y, hits=5, spread=0.01, confirmed=True) for k, (x, y) in enumerate(points)]


def test_ransac_with_a_heading_prior_takes_the_row_not_the_better_supported_line_across_it():
    row = [(0.8 * k, 0.0) for k in range(4)]
    across = [(1.6, 0.45 * k) for k in range(-2, 5) if k]
    robot = Pose2D(-1.5, -1.0, 0.0)
    free = fit_row(_tracks(row + across), robot, method="ransac")
    assert free is not None and abs(free.working.direction[0]) < 0.2  # without the prior: the line across
    fit = fit_row(_tracks(row + across), robot, method="ransac", prior=RowPrior(0.0, max_angle=0.6))
    assert fit is not None and abs(fit.working.direction[1]) < 0.05 and set(fit.working.inlier_ids) == {0, 1, 2, 3}


def test_spacing_agreement_and_suspected_missing_vines():
    line = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    assert spacing_agreement([(0.0, 0), (0.8, 0), (2.4, 0)], line, 0.8) == 1.0  # a gap of two spacings is a missing vine
    assert spacing_agreement([(0.0, 0), (1.1, 0), (2.2, 0)], line, 0.8) == 0.0
    missing = suspected_missing([(0.0, 0.0), (0.8, 0.0), (3.2, 0.1), (4.0, 0.1)], line, expected_vines=7)
    assert np.allclose(missing, [(1.6, 0.0333), (2.4, 0.0667), (4.8, 0.1)], atol=1e-3)
    assert not suspected_missing([(0.8 * k + 0.05 * math.sin(k), 0.0) for k in range(6)], line)


def test_the_approach_heading_comes_from_the_row_around_the_vine_not_two_jittered_trunks(tmp_path):
    # 6 cm lateral jitter, the shipped tree's defaults: the heading refitted through 2-3
    # trunks in view was off by up to 0.24 rad at the first vine (20.8 cm at the arm,
    # mean 11.3 cm, seed 1, with tangent_window 0); the row seen so far gives 8.9 / 4.6 cm
    row = write_variant(tmp_path / "jitter.yaml", "default_row", {"rows": {"vines": 6, "jitter": 0.06}})
    robot = make_sim_robot(row, "hyqreal", seed=1)
    context = MissionContext(robot=robot)
    result = Runner(build_tree(load_tree("vineyard_row"), context), context, rate_hz=10.0, max_time=400.0).run()
    score = robot.score()
    robot.close()
    assert result.reason == "success" and score.visited == 6
    # the last vine has no landmark beyond it: its 0.8 m last leg is open loop (13-16 cm
    # on this seed since the map follows unmeasured drift; 8.9 cm before, docs/accuracy.md)
    assert max(score.errors_m[:-1]) < 0.11 and max(score.errors_m) < 0.17 and score.stats()["mean_m"] < 0.065
    assert max(abs(a.heading_error_rad) for a in score.arrivals) < 0.12


def test_row_tangent_averages_jitter_and_follows_a_curve():
    from vinum_bt.geometry.arrival import row_tangent

    rng = np.random.default_rng(3)
    line = RowLine(point=(0.0, 0.0), direction=(1.0, 0.0))
    jittered = [(0.8 * k, float(rng.normal(0, 0.06))) for k in range(8)]
    d = row_tangent(jittered, jittered[3], line, band=0.3, window=1.7)
    assert d is not None and abs(math.atan2(d[1], d[0])) < 0.06
    first = row_tangent(jittered, jittered[0], line, band=0.3, window=3.0)  # the row's start: one-sided
    assert first is not None and abs(math.atan2(first[1], first[0])) < 0.08
    radius = 12.5  # curvature 0.08 / m
    arc = [(radius * math.sin(0.8 * k / radius), radius * (1 - math.cos(0.8 * k / radius))) for k in range(10)]
    at = 5
    tangent = 0.8 * at / radius
    d = row_tangent(arc, arc[at], RowLine(point=arc[0], direction=(math.cos(tangent), math.sin(tangent))), band=0.3, window=1.7)
    assert d is not None and abs(math.atan2(d[1], d[0]) - tangent) < 0.01
    assert row_tangent(arc[:2], arc[0], line, band=0.3, window=1.7) is None  # too few vines: the caller keeps its own
    # a row's end, the working line the whole row's chord (0.29 rad off there): a parabola
    # through the row seen so far (6+ vines over 3 m) gives the tangent, not a chord
    chord = math.atan2(arc[-1][1] - arc[0][1], arc[-1][0] - arc[0][0])
    whole = RowLine(point=arc[0], direction=(math.cos(chord), math.sin(chord)))
    end = row_tangent(arc, arc[-1], whole, band=0.3, window=5.0)
    assert end is not None and abs(math.atan2(end[1], end[0]) - 0.8 * 9 / radius) < 0.01
