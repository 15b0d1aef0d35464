"""Whole missions on the robustness benchmark's generated vineyards, at the seeds where
each of them once went wrong: every true vine visited, no false vine approached, exit 0.

Each case names what had failed there (the benchmark, ``vinum bench robustness``, found
them; docs/accuracy.md, "Robustness"):

* bark_grey, seed 2: the row's last trunk renders outside the bark window learned from
  the others; with no vine count known nothing said it was there, and the run exited 0
  with 5/6. The *end look* (a relaxed look one spacing past the last vine handled)
  finds it.
* fog_patches, seed 2: an arrival no landmark measured moved the map by the drift of the
  walk before (17 cm, where the true drift was 2 cm), and a vine's track was visited
  twice over, once as a false vine. The map now follows the drift the learned stride
  predicts for that walk.
* fog, seeds 1 and 2: the gap re-look's relaxed thresholds picked fog out of the image as
  a trunk; as a track it became a false vine. A re-look's detections now count only as
  one tight cluster at the expected position.
* clutter_beside, seeds 2 and 3: stakes in a line beside the row, both inside the band of
  a previous line the drift had moved; the refit through both kept neither and the row
  line ran between them, through a stake approached as a vine.
* clutter_dense, seed 5: after a corrective step the landmarks paired with stakes 0.3 m
  apart beside the path; the next step walked the base 0.6 m towards the row (59 cm),
  and a vine's arrival was scored at no vine. A measurement that disagrees with the
  arrival's measurement before by more than a step can drift is not used.
* missing, seed 5: the walks past the row's end and back to the gap drifted the map by
  more than half a spacing; realigned on the neighbouring trunk, the re-look took a vine
  already pruned for the missing one and the run exited 0. The tracks now move by the
  drift the learned stride predicts for those walks before they are fitted.
* posts_wooden, seeds 0 and 2: bark-brown row posts half a spacing from the vines beside
  them are trunks to the segmenter; the next-vine choice took a post for the next vine
  (seed 2: a false vine, exit 0) or the gaps it left for missing vines (seed 0: exit 4,
  four suspected missing, a 42 cm arrival). Once the spacing is known, a track within
  0.65 spacings of a vine handled is no vine of its own.
* posts_wooden seed 5 and clutter_dense seed 3: a walk drifted 0.2 m, half the 0.4 m
  between a vine and the post beside it (or between two stakes), and the arrival's
  landmarks paired closest first with the wrong neighbours: the corrective step walked
  0.4 m the wrong way and every later vine was one off (posts_wooden: 5/6, a false
  vine, exit 0). The landmarks now pair under the one drift most of them agree on.
* fog_patches seed 3: the last vine handled kept a track built in a fog patch, 0.33 m
  from its trunk; the end look found the next vine 0.44 m from that track, within the
  post rule's reach, and passed it by (5/6, exit 0). A vine sighted at close range
  before its walk now stands where the sighting saw it.
* clutter_beside seeds 1 and 5, fog_patches seed 3: a vine not sighted before its walk
  (the row's last, beside a stake line; one walked to from inside a fog patch) was
  never measured (13.5, 14.0 and 23.4 cm). It is now measured against the map: its
  track is the target, the other tracks seen again are the landmarks.
* fog_patches seed 5: a stride 13 % short, and from the third vine on each was walked to
  unsighted, inside or beside a patch. An unsighted walk left the map where it was, so
  each added its stride error to the next track's (23, 32, 42, 56 cm, the last vine
  reached twice, exit 0). Such a walk now moves the map by the drift the learned stride
  predicts; an arrival measured before its last step, by the drift it measured.
* posts_close, seeds 0 and 1: in a 0.5 m row the posts stand 0.25 m from the vines
  beside them, inside the 0.3 m clustering window; a post's detections and a vine's were
  averaged into one track between the two, approached as a vine (seed 0: 4/6 and a
  false vine, exit 0; seed 1: 5/6, 27 cm, exit 0). Once the spacing is known the window
  narrows to 0.3 spacings (seed 2 needed 0.3: at 0.4 a track merged with a post
  before the spacing was known was still pulled onto it).
* posts_close, seed 4: at vine 1 the measurement after the corrective step disagreed with
  the one before it, and the first stood; the map it left put vine 3's track 12 cm
  towards the post beside it, whose detections then pulled the track onto the post
  (5/6, 25 cm, exit 4). Two measurements that disagree are now settled by a look at the
  target itself.
* bark_grey, seed 1: two of the row's six trunks are grey with a green-yellow cast, the
  grass's own hue and nearly its saturation; no colour window holds them and not the
  ground, and the run ended 4/6, exit 4. Colours of the ground now count as bark where
  the frame's depth shows the pixel standing clear of the ground.
* clutter_dense seeds 10 and 13: three stakes lined up a metre beside the row,
  between it and the robot, were taken for the row's other side, and the nearer line
  was worked (seed 10: 1/6, exit 4; seed 13: 0 of 6 vines, 3 false, exit 0). Two lines with no alley between
  them that the robot could stand in are not both the row: the one holding more
  trunks is, on a tie the one along the row heading the mission was given.
* clutter_dense seeds 66 and 111: the row's last vine, walked to with no landmark
  beyond it, its walk ending turned to look at it. The look saw the trunk 21 and 25 cm
  from its sighting, where the learned stride predicted 8 and 14 cm of that, and its
  gate, applied to the whole shift, refused it: the arrival went unmeasured, the arm
  stood 20 cm short, scored at no vine (5/6, a false vine, exit 0). The gate now
  applies to what the stride does not predict.
* clutter_dense seed 93: the line through two stakes passed vines 1 and 3 within the
  15 cm threshold, 12 and 15 cm off: four regularly spaced inliers beat the row's three,
  and the row was worked at -0.28 rad (5/6, a false vine, exit 0, the last arrival 104
  cm off). RANSAC's inliers now weigh less the farther they stand off the line.
* clutter_dense seed 75: the row line tilted onto stakes between the robot and the
  row; three stakes were handled for two vines, one of them 8 cm along the row from
  a true vine, and the run exited 0 with 4/6. Two vines handled nearer each other
  along the row than a third of its spacing now make the row incomplete (exit 4). (tests/test_row_outcome.py)
* fog_patches seeds 3 and 5: inside a patch the bark fades out of the window the
  segmenter learned in clear air, and the sighting, the check and the look all saw
  nothing (18.3 cm; 10 and 15). Frames that show no object at all are now looked at
  again with relaxed thresholds.
"""

from __future__ import annotations

import pytest

from vinum_bt.bench.accuracy import METHODS
from vinum_bt.bench.mission import simulate_mission
from vinum_bt.bench.robustness import VARIANTS, write_variants
from vinum_bt.runner.loop import INCOMPLETE_EXIT

_PARAMS = {v.name: v.params for v in VARIANTS}


@pytest.fixture(scope="module")
def variants(tmp_path_factory):
    return write_variants(tmp_path_factory.mktemp("variants"))


def _ours(variants, name: str, seed: int, **extra):
    return simulate_mission("vineyard_row", variants[name], "hyqreal", {**METHODS["ours"], **_PARAMS[name], **extra}, seed)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "seed", "bound"),
    [
        ("bark_grey", 1, 0.15),
        ("bark_grey", 2, 0.15),
        ("fog_patches", 2, 0.15),
        ("fog_patches", 3, 0.1),  # 18.3 cm at vine 3 before frames that show nothing were looked at again, relaxed (6.3 now)
        ("fog_patches", 5, 0.1),  # 13-17 cm at vines 4-6, walked to unsighted, before the relaxed look (3.6 now)
        ("fog", 1, 0.15),
        ("fog", 2, 0.15),
        ("clutter_beside", 2, 0.15),
        ("clutter_beside", 3, 0.15),
        ("clutter_dense", 3, 0.2),  # vine 3: 16.5 cm (41 before the landmarks paired under one drift)
        ("clutter_dense", 5, 0.15),
        ("clutter_dense", 10, 0.1),  # three stakes a metre beside the row worked as the row: 1/6, 3 false vines, exit 4
        ("clutter_dense", 13, 0.1),  # the same: 0/6, 3 false vines, exit 0
        ("clutter_dense", 66, 0.1),  # the last vine's look, gated on the whole shift, refused a true 20 cm: 5/6, exit 0
        ("clutter_dense", 111, 0.1),  # the same, a true 21 cm
        ("clutter_dense", 93, 0.3),  # the first row line through two vines and two stakes, at -0.28 rad: 5/6, exit 0 (vine 1: 27.8 cm, its sighting moved 29 cm)
        ("posts_wooden", 0, 0.15),
        ("posts_wooden", 2, 0.15),
        ("posts_wooden", 5, 0.15),
        ("posts_close", 0, 0.15),
        ("posts_close", 1, 0.15),
        ("posts_close", 2, 0.15),
        ("posts_close", 4, 0.15),
    ],
)
def test_every_vine_of_a_vineyard_never_shipped_is_visited_and_nothing_else(variants, name, seed, bound):
    score = _ours(variants, name, seed)
    assert (score.visited, score.false_vines, score.suspected_missing) == (score.total, 0, 0), score
    assert score.exit_code == 0 and score.outcome == "success"
    assert len(score.errors_m) == score.total  # no vine reached twice
    *measured, last = score.errors_m
    assert max(measured) < bound
    assert last < 0.2  # the row's last vine: no landmark after its walk, its last leg is open loop (docs/accuracy.md, "Still open")


@pytest.mark.slow
def test_without_the_end_look_the_last_vine_of_an_unseen_bark_is_passed_by(variants):
    """What the end look buys: the same run without it misses the last vine (and says nothing, with no vine count known)."""
    score = _ours(variants, "bark_grey", 2, end_look=False)
    assert score.visited == score.total - 1


@pytest.mark.slow
def test_a_dead_vine_is_named_missing_not_filled_with_a_vine_already_pruned(variants):
    score = _ours(variants, "missing", 5)
    assert (score.visited, score.false_vines, score.suspected_missing) == (score.total, 0, 1), score
    assert score.exit_code == INCOMPLETE_EXIT


@pytest.mark.slow
@pytest.mark.parametrize(("name", "seed", "vine"), [("clutter_beside", 5, 5), ("fog_patches", 3, 3)])
def test_a_vine_not_sighted_before_its_walk_is_measured_against_the_map(variants, name, seed, vine):
    # fog_patches: without the relaxed look, which sights this vine now, it is walked to unsighted
    measured = _ours(variants, name, seed, relax_blind=False).errors_m[vine]
    unmeasured = _ours(variants, name, seed, track_landmarks=False, relax_blind=False).errors_m[vine]
    assert measured < 0.05 < 0.13 < unmeasured


@pytest.mark.slow
def test_inside_a_fog_patch_frames_that_show_nothing_are_looked_at_again_relaxed(variants):
    """fog_patches seed 5: the bark fades out of the window learned in clear air, and the segmenter sees nothing.

    Without the relaxed second look, vines 3-6 are walked to unsighted and never
    measured (9.9 and 13.0 cm at the last two; one arrival measured of six); with it
    every vine is sighted and its arrival measured. One check after a corrective step
    (vine 4, in the second patch) sees no landmark again, and that arrival ends
    unmeasured after its step (1.5 cm).
    """
    relaxed = _ours(variants, "fog_patches", 5)
    blind = _ours(variants, "fog_patches", 5, relax_blind=False)
    assert len(relaxed.residuals_m) >= relaxed.total - 1 and max(relaxed.errors_m) < 0.07
    assert len(blind.residuals_m) <= blind.total - 4 and max(blind.errors_m) > 0.12


@pytest.mark.slow
def test_in_a_close_row_the_clustering_window_narrows_so_a_post_is_not_averaged_into_a_vine(variants):
    """posts_close seed 0: without the narrowed window a vine and the post beside it are one track, and the run exits 0 with vines missed."""
    narrowed = _ours(variants, "posts_close", 0)
    fixed = _ours(variants, "posts_close", 0, cluster_spacing_fraction=0.0)
    assert (narrowed.visited, narrowed.false_vines) == (narrowed.total, 0)
    assert fixed.visited < fixed.total and fixed.false_vines > 0
