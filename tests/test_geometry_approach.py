"""Approach poses and the next-vine choice: distance d, parallel, arm side, never behind or handled."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from vinum_bt.geometry.approach import approach_pose, arm_base_of
from vinum_bt.geometry.next_vine import look_ahead_pose, post_reach, same_trunk_ids, select_next_vine
from vinum_bt.geometry.vine_book import VineBook
from vinum_bt.types import Pose2D, RowLine, VineStatus, VineTrack, wrap_angle

finite = st.floats(-30.0, 30.0, allow_nan=False)
heading = st.floats(-math.pi, math.pi, allow_nan=False)


def _cross(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _line(theta: float, point=(0.0, 0.0)) -> RowLine:
    return RowLine(point=point, direction=(math.cos(theta), math.sin(theta)))


@given(
    theta=heading,
    trunk=st.tuples(finite, finite),
    robot=st.tuples(finite, finite),
    d=st.floats(0.2, 2.0),
    mount=st.tuples(st.floats(-0.8, 0.8), st.floats(-0.4, 0.4)),
    side=st.sampled_from(["left", "right"]),
)
def test_the_arm_base_lies_at_distance_d_beside_the_trunk_parallel_to_the_row(theta, trunk, robot, d, mount, side):
    row = _line(theta, trunk)
    u = np.array(row.direction)
    lateral = _cross(u, np.array(robot) - np.array(trunk))
    assume(abs(lateral) > 1e-3)  # the robot is on one side of the row
    a = approach_pose(7, trunk, row, robot, d, mount, side)
    arm = np.array(a.arm_base)
    assert a.vine_id == 7
    assert math.dist(arm, trunk) == pytest.approx(d, abs=1e-9)
    assert float(np.dot(arm - np.array(trunk), u)) == pytest.approx(0.0, abs=1e-9)  # beside, not ahead
    assert np.sign(_cross(u, arm - np.array(trunk))) == np.sign(lateral)  # robot's side
    assert abs(math.sin(wrap_angle(a.goal.yaw - theta))) < 1e-9  # parallel to the row
    assert arm_base_of(a.goal, mount) == pytest.approx(a.arm_base, abs=1e-9)  # the arm base, not the body
    # the trunk is on the arm's side of the body
    to_trunk = np.array(trunk) - np.array(a.arm_base)
    left = np.array([-math.sin(a.goal.yaw), math.cos(a.goal.yaw)])
    assert float(np.dot(to_trunk, left)) == pytest.approx(d if side == "left" else -d, abs=1e-9)


def test_a_left_arm_on_the_right_of_the_row_faces_down_the_row():
    row = _line(0.0, (0.0, 1.0))  # vines along +x at y = 1, robot below them
    a = approach_pose(1, (2.0, 1.0), row, (0.0, 0.0), 0.6, (0.5, 0.1), "left")
    assert a.goal.yaw == pytest.approx(0.0)
    assert a.arm_base == pytest.approx((2.0, 0.4))
    assert (a.goal.x, a.goal.y) == pytest.approx((1.5, 0.3))


vine_sets = st.lists(st.tuples(st.floats(-10, 10), st.floats(-1.0, 1.0), st.booleans()), min_size=0, max_size=25)


@given(
    vines=vine_sets,
    reference=st.tuples(st.floats(-10, 10), st.floats(-2, 2)),
    handled_mask=st.lists(st.booleans(), min_size=25, max_size=25),
    theta=heading,
)
def test_the_next_vine_is_never_behind_and_never_handled(vines, reference, handled_mask, theta):
    c, s = math.cos(theta), math.sin(theta)

    def rot(x, y):
        return (c * x - s * y, s * x + c * y)

    handled = {i + 1 for i, h in zip(range(len(vines)), handled_mask) if h}
    done = [(x, y) for i, (x, y, _) in enumerate(vines) if i + 1 in handled]

    def near_done(x, y):
        return min((math.hypot(x - hx, y - hy) for hx, hy in done), default=math.inf)

    # keep clear of the boundaries, where rotation round-off could tip a decision
    assume(all(abs(abs(y) - 0.6) > 1e-6 and abs(x - reference[0] + 0.25) > 1e-6 and abs(near_done(x, y) - 0.3) > 1e-6 for x, y, _ in vines))
    tracks = [VineTrack(i + 1, *rot(x, y), 3, 0.0, confirmed) for i, (x, y, confirmed) in enumerate(vines)]
    choice = select_next_vine(tracks, _line(theta), rot(*reference), handled, 0.6, 0.25, same_vine_radius=0.3)
    eligible = [x for i, (x, y, ok) in enumerate(vines) if ok and (i + 1) not in handled and abs(y) <= 0.6 and x >= reference[0] - 0.25 and near_done(x, y) > 0.3]
    if choice is None:
        assert not eligible
        return
    assert choice.id not in handled and choice.confirmed
    along = choice.x * c + choice.y * s
    assert along >= reference[0] - 0.25 - 1e-9  # never behind the arm base
    assert along <= min(eligible) + 1e-9  # the nearest ahead


def test_look_ahead_walks_down_the_row_at_the_same_offset():
    row = _line(math.pi / 2)
    goal = look_ahead_pose(row, Pose2D(0.6, 1.0, 0.3), 2.0)
    assert (goal.x, goal.y, goal.yaw) == pytest.approx((0.6, 3.0, math.pi / 2))
    with pytest.raises(ValueError):
        look_ahead_pose(row, Pose2D(0, 0), 0.0)


def test_the_vine_book_only_moves_forward_and_lists_handled_vines():
    book = VineBook()
    book.mark(1, 0.0, 0.0, VineStatus.REACHED, 1.0)
    book.mark(1, 0.0, 0.0, VineStatus.PRUNED, 2.0)
    book.mark(1, 0.0, 0.0, VineStatus.REACHED, 3.0)
    book.mark(2, 0.8, 0.0, VineStatus.SKIPPED, 4.0, reason="unreachable")
    assert book.get(1).status is VineStatus.PRUNED
    assert book.get(2).reason == "unreachable"
    assert book.handled_ids() == {1, 2}
    assert book.count(VineStatus.PRUNED) == 1 and 3 not in book


def test_a_handled_vine_is_found_where_its_track_is_now():
    """The map follows the measured drift (the tracks move); the book's positions are of the moment each vine was marked."""
    book = VineBook()
    book.mark(1, 0.0, 0.0, VineStatus.PRUNED, 1.0)
    book.mark(2, 0.8, 0.0, VineStatus.SKIPPED, 2.0)
    book.mark(3, 1.6, 0.0, VineStatus.MISSING, 3.0)
    moved = [VineTrack(1, 0.3, 0.4, 5, 0.0, True), VineTrack(3, 1.9, 0.4, 5, 0.0, True), VineTrack(9, 5.0, 5.0, 5, 0.0, True)]
    assert book.found() == [(0.0, 0.0), (0.8, 0.0)]
    assert book.found(moved) == [(0.3, 0.4), (0.8, 0.0)]  # vine 2 has no track left: where it was marked; 3 is not found


@given(
    st.floats(-10, 10),
    st.floats(-10, 10),
    st.floats(0, 2 * math.pi),
    st.floats(0.0, 1.2),
    st.floats(0.05, 0.8),
)
def test_a_track_within_the_radius_of_a_handled_vine_is_that_vine_seen_twice(x, y, bearing, distance, radius):
    assume(abs(distance - radius) > 1e-6)
    handled = VineTrack(1, x, y, 3, 0.0, True)
    other = VineTrack(2, x + distance * math.cos(bearing), y + distance * math.sin(bearing), 3, 0.0, True)
    assert same_trunk_ids([handled, other], {1}, radius) == ({2} if distance < radius else set())
    assert same_trunk_ids([handled, other], set(), radius) == set()  # nothing handled: nothing seen twice


@given(
    theta=heading,
    spacing=st.floats(0.5, 1.5),
    handled=st.integers(3, 8),
    post=st.floats(0.4, 0.6),
    beside=st.floats(0.3, 0.8),
    jitter=st.lists(st.floats(-0.05, 0.05), min_size=9, max_size=9),
)
def test_a_post_half_a_spacing_past_the_vines_handled_is_never_the_next_vine_but_a_stake_beside_them_counts(theta, spacing, handled, post, beside, jitter):
    """Once three vines are handled the spacing is known: a track in line with the last, half a spacing (0.4-0.6) on, is a row post; clutter beside the row is not."""
    line = _line(theta)
    u, n = np.array(line.direction), np.array([-line.direction[1], line.direction[0]])

    def at(s: float, off: float = 0.0) -> tuple[float, float]:
        return (float(s * u[0] + off * n[0]), float(s * u[1] + off * n[1]))

    scale = spacing / 0.8
    vines = [VineTrack(k, *at(k * spacing + jitter[k] * scale, 0.5 * jitter[-1 - k] * scale), 5, 0.01, True) for k in range(handled + 1)]
    last = (handled - 1) * spacing + jitter[handled - 1] * scale
    done = {v.id for v in vines[:handled]}
    found = [(v.x, v.y) for v in vines[:handled]]
    reach = post_reach(found, line, fraction=0.65)
    assert 0.65 * spacing * 0.85 < reach < 0.65 * spacing * 1.15  # the spacing the vines show, give or take their jitter
    the_post = VineTrack(99, *at(last + post * spacing), 5, 0.01, True)
    choice = select_next_vine([*vines, the_post], line, at(last), done, 0.4, 0.25, 0.3, reach)
    assert choice is not None and choice.id == handled  # the vine a spacing on, not the post before it
    a_stake = VineTrack(98, *at(last + post * spacing, beside), 5, 0.01, True)
    assert same_trunk_ids([*vines, a_stake], done, 0.3, line, reach) == set()  # beside the row, however near: not a post
    assert post_reach(found[:2], line, fraction=0.65) == 0.0  # two vines show no spacing: no post is known
    assert post_reach(found[:2], line, spacing=spacing, fraction=0.65) == 0.65 * spacing  # ... unless the spacing is known
