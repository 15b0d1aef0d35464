"""The clustering filter (Algorithm 1): rolling averages, confirmation, stable ids, order, hashing."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from vinum_bt.geometry.clustering import ClusterFilter
from vinum_bt.geometry.paper_clustering import PaperClusterFilter
from vinum_bt.types import TrunkDetection

coord = st.floats(-50.0, 50.0, allow_nan=False)
offset = st.floats(-0.1, 0.1, allow_nan=False)


@given(centre=st.tuples(coord, coord), offsets=st.lists(st.tuples(offset, offset), min_size=1, max_size=30))
def test_rolling_average_is_the_mean_of_the_merged_detections(centre, offsets):
    cluster = ClusterFilter(radius=0.5, min_hits=2)
    xs = [centre[0] + dx for dx, _ in offsets]
    ys = [centre[1] + dy for _, dy in offsets]
    ids = {cluster.update(x, y).track_id for x, y in zip(xs, ys)}
    assert ids == {1}
    track = cluster.track(1)
    assert track.hits == len(offsets)
    assert track.x == pytest.approx(np.mean(xs), abs=1e-9)
    assert track.y == pytest.approx(np.mean(ys), abs=1e-9)
    rms = math.sqrt(np.mean((np.array(xs) - np.mean(xs)) ** 2 + (np.array(ys) - np.mean(ys)) ** 2))
    assert track.spread == pytest.approx(rms, abs=1e-6)


def test_a_track_is_confirmed_only_when_hits_exceed_min_hits():
    cluster = ClusterFilter(radius=0.3, min_hits=2)
    updates = [cluster.update(1.0, 1.0) for _ in range(3)]
    assert [u.confirmed_now for u in updates] == [False, False, True]
    assert [t.id for t in cluster.confirmed()] == [1]
    cluster.update(5.0, 5.0)
    cluster.update(5.0, 5.1)
    assert [t.id for t in cluster.confirmed()] == [1]  # two hits are not enough


def test_a_detection_merges_into_the_nearest_track_only():
    cluster = ClusterFilter(radius=1.0, min_hits=0)
    cluster.update(0.0, 0.0)
    cluster.update(1.5, 0.0)  # new track: 1.5 > r
    update = cluster.update(0.9, 0.0)  # within r of both, nearer to track 2
    assert update.track_id == 2
    assert cluster.track(1).hits == 1 and cluster.track(2).hits == 2


def test_ids_are_stable_and_never_reused():
    cluster = ClusterFilter(radius=0.3)
    first = [cluster.update(float(i), 0.0).track_id for i in range(5)]
    again = [cluster.update(float(i) + 0.05, 0.0).track_id for i in range(5)]
    assert first == again == [1, 2, 3, 4, 5]


def _scene(seed: int, n_trunks: int, per_trunk: int, noise: float, spacing: float):
    rng = np.random.default_rng(seed)
    trunks = [(i * spacing, (i % 2) * spacing * 0.5) for i in range(n_trunks)]
    detections = [(x + rng.uniform(-noise, noise), y + rng.uniform(-noise, noise)) for x, y in trunks for _ in range(per_trunk)]
    return trunks, detections


@given(seed=st.integers(0, 10_000), shuffle_seed=st.integers(0, 10_000), per_trunk=st.integers(1, 6))
def test_detection_order_changes_the_confirmed_set_by_no_more_than_the_tolerance(seed, shuffle_seed, per_trunk):
    radius, noise = 0.3, 0.1  # noise < r / 2 and spacing > 4 r: the paper's regime
    _, detections = _scene(seed, n_trunks=8, per_trunk=per_trunk, noise=noise, spacing=1.5)
    shuffled = list(detections)
    random.Random(shuffle_seed).shuffle(shuffled)
    a, b = ClusterFilter(radius, 2), ClusterFilter(radius, 2)
    for x, y in detections:
        a.update(x, y)
    for x, y in shuffled:
        b.update(x, y)
    pa = sorted((t.x, t.y) for t in a.confirmed())
    pb = sorted((t.x, t.y) for t in b.confirmed())
    assert len(pa) == len(pb)
    for (xa, ya), (xb, yb) in zip(pa, pb):
        assert math.hypot(xa - xb, ya - yb) <= 2 * noise


def test_matches_the_papers_linear_scan_when_trunks_are_far_apart():
    _, detections = _scene(3, n_trunks=10, per_trunk=4, noise=0.1, spacing=1.5)
    hashed, paper = ClusterFilter(0.3, 2), PaperClusterFilter(0.3, 2)
    cgt: list[tuple[float, float]] = []
    for x, y in detections:
        hashed.update(x, y)
        cgt = paper.update(x, y)
    ours = sorted((round(t.x, 9), round(t.y, 9)) for t in hashed.confirmed())
    theirs = sorted((round(x, 9), round(y, 9)) for x, y in cgt)
    assert ours == theirs


def test_a_track_that_drifts_across_a_cell_border_is_still_found():
    cluster = ClusterFilter(radius=0.3, min_hits=0)
    cluster.update(0.29, 0.0)  # cell 0
    for _ in range(20):
        cluster.update(0.35, 0.0)  # mean drifts into cell 1
    assert len(cluster) == 1
    assert cluster.update(0.62, 0.0).track_id == 1  # > r from the old position, within r of the mean


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="radius"):
        ClusterFilter(radius=0.0)
    with pytest.raises(ValueError, match="min_hits"):
        ClusterFilter(radius=0.3, min_hits=-1)
    with pytest.raises(ValueError, match="finite"):
        ClusterFilter(radius=0.3).update(float("nan"), 0.0)


def test_with_min_views_a_vine_is_confirmed_only_once_seen_from_two_places():
    cluster = ClusterFilter(radius=0.3, min_hits=2, min_views=2, view_separation=0.3)
    for _ in range(10):  # ten frames from one standpoint: a fog blob or a trunk, who knows
        cluster.update(1.0, 1.0, viewpoint=(0.0, 0.0))
    assert cluster.confirmed() == []
    cluster.update(1.0, 1.0, viewpoint=(0.1, 0.0))  # too close to count as another viewpoint
    assert cluster.confirmed() == []
    assert cluster.update(1.02, 1.0, viewpoint=(0.5, 0.0)).confirmed_now
    assert [t.id for t in cluster.confirmed()] == [1]
    assert ClusterFilter(0.3, 2).update(1.0, 1.0).track_id == 1  # the paper's filter needs no viewpoint


def test_stale_unconfirmed_tracks_expire_and_confirmed_ones_stay():
    cluster = ClusterFilter(radius=0.3, min_hits=2, stale_after=5.0)
    for t in range(3):
        cluster.update(0.0, 0.0, stamp=float(t))  # confirmed at the third hit
    cluster.update(0.0, 0.0, stamp=3.0)
    cluster.update(2.0, 0.0, stamp=1.0)  # a one-off false positive
    assert cluster.expire(5.5) == []
    assert cluster.expire(6.5) == [2]
    assert [t.id for t in cluster.tracks()] == [1] and cluster.expire(100.0) == []
    assert cluster.update(2.0, 0.0, stamp=7.0).created  # seen again: a new track, a new id
    assert ClusterFilter(0.3, 2).expire(1e9) == []


@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=1, max_size=30), st.integers(2, 4))
def test_more_views_needed_never_confirms_more_vines(points, views):
    plain, strict = ClusterFilter(0.3, 1), ClusterFilter(0.3, 1, min_views=views)
    for k, (x, y) in enumerate(points):
        vp = (0.5 * (k % 3), 0.0)
        plain.update(x, y, viewpoint=vp)
        strict.update(x, y, viewpoint=vp)
    assert {t.id for t in strict.confirmed()} <= {t.id for t in plain.confirmed()}
    with pytest.raises(ValueError):
        ClusterFilter(0.3, 1, min_views=0)


ranged = st.tuples(offset, offset, st.floats(0.3, 8.0, allow_nan=False))


@given(centre=st.tuples(coord, coord), detections=st.lists(ranged, min_size=1, max_size=20))
def test_range_weighting_is_the_inverse_depth_variance_weighted_mean(centre, detections):
    cluster = ClusterFilter(radius=0.5, min_hits=0, range_weighting=True)
    cluster.update_many([TrunkDetection(0.0, centre[0] + dx, centre[1] + dy, range_m=z) for dx, dy, z in detections])
    (track,) = cluster.tracks()
    w = np.array([1.0 / max(z, 1.0) ** 4 for _, _, z in detections])
    q = np.array([(centre[0] + dx, centre[1] + dy) for dx, dy, _ in detections])
    mean = (w[:, None] * q).sum(axis=0) / w.sum()
    assert track.x == pytest.approx(mean[0], abs=1e-9) and track.y == pytest.approx(mean[1], abs=1e-9)
    spread = math.sqrt((w * ((q - mean) ** 2).sum(axis=1)).sum() / w.sum())
    assert track.spread == pytest.approx(spread, abs=1e-9)
    assert track.hits == len(detections)


@given(detections=st.lists(ranged, min_size=1, max_size=20))
def test_without_range_weighting_the_range_changes_nothing(detections):
    weighted_off, no_range = ClusterFilter(0.5, 0), ClusterFilter(0.5, 0)
    weighted_off.update_many([TrunkDetection(0.0, dx, dy, range_m=z) for dx, dy, z in detections])
    for dx, dy, _ in detections:
        no_range.update(dx, dy)
    assert weighted_off.tracks() == no_range.tracks()


def test_a_near_view_outweighs_many_far_ones():
    # a trunk seen 10 times from 3 m (2 cm off, as far depth is) and twice from 1 m (exact)
    cluster = ClusterFilter(0.3, 2, range_weighting=True)
    cluster.update_many([TrunkDetection(0.0, 2.02, 0.0, range_m=3.0)] * 10 + [TrunkDetection(0.0, 2.0, 0.0, range_m=1.0)] * 2)
    assert cluster.confirmed()[0].x == pytest.approx(2.0 + 0.02 * 10 / 81 / (10 / 81 + 2), abs=1e-12)  # within 1.1 mm
    with pytest.raises(ValueError, match="weight"):
        cluster.update(0.0, 0.0, weight=0.0)


def test_a_vine_placed_where_a_close_sighting_saw_it_keeps_its_number_and_takes_the_detections_there():
    f = ClusterFilter(radius=0.3, min_hits=2)
    for _ in range(3):
        f.update(2.0, 0.0)
    (vine,) = f.confirmed()
    f.place(vine.id, 1.7, 0.05)
    (moved,) = f.confirmed()
    assert (moved.id, moved.hits, moved.x, moved.y) == (vine.id, vine.hits, 1.7, 0.05)
    assert f.update(1.68, 0.05).created is False  # a detection at the trunk joins it
    assert f.update(2.0, 0.0).created is True  # where the track stood before is another object now
    with pytest.raises(KeyError):
        f.place(99, 0.0, 0.0)


def test_a_narrowed_window_keeps_a_post_a_quarter_metre_from_a_vine_apart_and_never_widens():
    f = ClusterFilter(radius=0.3, min_hits=0)
    vine = f.update(0.0, 0.0).track_id
    assert f.update(0.25, 0.0).track_id == vine  # r = 0.3: the post's detection is averaged into the vine
    f = ClusterFilter(radius=0.3, min_hits=0)
    vine = f.update(0.0, 0.0).track_id
    assert f.narrow(0.2) is True and f.radius == 0.2
    assert f.update(0.25, 0.0).created  # its own track now
    assert f.update(0.05, 0.0).track_id == vine  # the vine's own detections still join it
    assert f.narrow(0.3) is False and f.narrow(0.2) is False and f.radius == 0.2
    with pytest.raises(ValueError, match="radius"):
        f.narrow(0.0)


@given(points=st.lists(st.tuples(coord, coord), min_size=1, max_size=40), radius=st.floats(0.05, 0.29))
@example(points=[(0.0, 0.0), (0.0, 0.25)], radius=0.25)  # exactly r away: within r, as Algorithm 1's box includes its border
@example(points=[(0.0, 0.25), (0.0, -6.054383761172986e-82)], radius=0.25)  # ... and two grid cells apart
@example(points=[(0.0, -6.054383761172986e-82), (0.0, 0.25)], radius=0.25)  # ... a hair beyond r, rounded to r
def test_after_narrowing_each_detection_joins_the_track_a_linear_scan_finds(points, radius):
    """Re-filed in the narrower grid, the hash lookup still finds the nearest track within the new radius."""
    f = ClusterFilter(radius=0.3, min_hits=0)
    for x, y in points[: len(points) // 2]:
        f.update(x, y)
    f.narrow(radius)
    for x, y in points[len(points) // 2 :]:
        near = [t for t in f.tracks() if (t.x - x) ** 2 + (t.y - y) ** 2 <= radius * radius]
        update = f.update(x, y)
        assert update.created == (not near)
