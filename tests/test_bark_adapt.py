"""Bark that adapts: ``bark_robust`` learns the row's own bark inside bark's natural range.

Painted images for the segmenter itself (grey-brown trunks, a grey post, a green canopy,
a saturated stake, bark the grass's colour), and a whole mission on a bark shade no
shipped scenario has.
"""

from __future__ import annotations

import numpy as np
import pytest

from vinum_bt.perception.pipeline import make_segmenter
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.sim.variants import write_variant
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree

GROUND = (96, 104, 72)  # the simulator's grass
GREY_BROWN = [(112, 98, 86), (104, 92, 82), (118, 102, 90)]  # three vines of one grey-brown row, HSV S 50-60
POST = (128, 128, 128)
CANOPY = (70, 112, 40)
ORANGE_STAKE = (150, 80, 20)  # bark-hued but far more saturated than this row's bark
GRASS_GREY = (101, 110, 85)  # grey bark with a green-yellow cast: HSV (41, 58, 110), the grass's (38, 78, 104) hue and nearly its saturation


def _image(bars: list[tuple[int, tuple[int, int, int]]], seed: int = 0, canopy: bool = True) -> np.ndarray:
    """A 320x240 frame: ground, a green canopy across the top, and upright 14-pixel bars at the given columns."""
    rgb = np.empty((240, 320, 3), np.float32)
    rgb[:] = GROUND
    if canopy:
        rgb[10:70, :] = CANOPY
    for x, colour in bars:
        rgb[40:220, x : x + 14] = colour
    rgb += np.random.default_rng(seed).normal(0.0, 2.0, rgb.shape)
    return np.clip(rgb, 0, 255).astype(np.uint8)


def _columns(instances) -> list[int]:
    """The instances' left edges, to the nearest 10 pixels (the bars stand at multiples of 10)."""
    return sorted(int(round(i.box[0] / 10) * 10) for i in instances)


def test_grey_brown_trunks_are_found_and_a_post_or_the_canopy_never():
    trunks = [(40, GREY_BROWN[0]), (120, GREY_BROWN[1]), (200, GREY_BROWN[2])]
    assert make_segmenter("bark").segment(_image(trunks)) == []  # the paper's bark window: nothing
    segmenter = make_segmenter("bark_robust")
    for seed in range(3):  # 9 trunk blobs: enough to learn from (adapt_trunks 6)
        assert _columns(segmenter.segment(_image([*trunks, (270, POST)], seed))) == [40, 120, 200]
    window = segmenter.learned()
    assert window is not None
    # learned inside the envelope: not the grass's or the canopy's green (hue ~38 and up), not a grey post's saturation
    assert window.low[1] >= 20 and (window.high[0] <= 36 or window.high[0] >= 165)
    assert _columns(segmenter.segment(_image([*trunks, (270, POST)], seed=5))) == [40, 120, 200]


def test_the_learned_window_is_the_rows_bark():
    trunks = [(40, GREY_BROWN[0]), (120, GREY_BROWN[1]), (200, GREY_BROWN[2])]
    # before it has seen the row, an orange stake is bark: inside bark's natural range
    assert _columns(make_segmenter("bark_robust").segment(_image([*trunks, (270, ORANGE_STAKE)]))) == [40, 120, 200, 270]
    segmenter = make_segmenter("bark_robust")
    for seed in range(2):
        segmenter.segment(_image(trunks, seed))
    assert segmenter.learned() is not None
    # learned on grey-brown bark, an orange stake is no longer this row's bark
    assert _columns(segmenter.segment(_image([*trunks, (270, ORANGE_STAKE)], seed=4))) == [40, 120, 200]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("bark", "seed"),
    [
        pytest.param((112, 98, 86), 0, id="grey-brown"),  # HSV S ~35 as rendered: the window before bark_robust's envelope (S >= 40) found none of it
        pytest.param((104, 108, 88), 1, id="lichen-grey"),  # a green-yellow cast, the grass's hue: without the depth's help no row was even found (0/5, exit 1)
    ],
)
def test_a_row_of_an_unseen_bark_is_visited_vine_by_vine(tmp_path, bark, seed):
    row = write_variant(tmp_path / "bark.yaml", "default_row", {"rows": {"vines": 5}, "trunk": {"colour": list(bark), "colour_jitter": 8}})
    robot = make_sim_robot(row, "hyqreal", seed=seed)
    context = MissionContext(robot=robot)
    result = Runner(build_tree(load_tree("vineyard_row"), context), context, rate_hz=10.0, max_time=300.0).run()
    robot.close()
    score = robot.score()
    assert score.visited == 5 and not score.false_vines, score.table()
    assert result.reason == "success" and result.exit_code == 0
    assert max(score.errors_m) < 0.1


def test_bark_the_grass_colour_is_found_only_where_depth_shows_it_standing_clear_of_the_ground():
    image = _image([(40, GREY_BROWN[0]), (120, GRASS_GREY)], canopy=False)
    segmenter = make_segmenter("bark_robust")
    assert _columns(segmenter.segment(image)) == [40]  # an image alone: the grass's own colours are left out
    standing = np.zeros(image.shape[:2], bool)
    standing[40:215, :] = True  # depth says: everything above the bars' feet stands clear of the ground, the ground itself too
    assert len(segmenter.segment(image, above_ground=standing)) == 1  # ... then the grass is one blob with the bars
    standing[:] = False
    standing[40:215, 40:54] = standing[40:215, 120:134] = True  # depth says: the two bars stand, the ground lies
    assert _columns(segmenter.segment(image, above_ground=standing)) == [40, 120]
    with pytest.raises(ValueError, match="the above-ground mask is .10, 10.*the image .240, 320."):
        segmenter.segment(image, above_ground=np.zeros((10, 10), bool))
