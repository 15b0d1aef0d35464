"""FrameBatch: a few frames from one standpoint, and the relaxed second look when they show nothing.

Inside a fog patch the bark's colour fades out of the window the colour segmenter
learned in clear air; the trunk a metre away is still plain to see with the whole
bark range. A batch whose frames show no object at all within its range looks again
with the fallback sensing, once, at more frames, and keeps only what holds still in all
of them (relaxed thresholds pick fog and shadow out of the image too); frames that show
something are never looked at again, so clear air costs nothing.
"""

from __future__ import annotations

import py_trees
import pytest

from behaviours.correction import RELAXED_FRAMES, FrameBatch
from vinum_bt.bench.accuracy import METHODS
from vinum_bt.events import Residual, Sighted
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.runner.context import MissionContext
from vinum_bt.runner.loop import Runner
from vinum_bt.tree import build_tree, load_tree
from vinum_bt.types import Pose2D, TrunkDetection

HERE = Pose2D(0.0, 0.0, 0.0)


class _Frames:
    """A stand-in for TrunkSensing: one prepared frame's detections per poll."""

    def __init__(self, frames: list[list[tuple[float, float]]]) -> None:
        self.frames = list(frames)
        self.polls = 0

    def poll(self) -> list[TrunkDetection] | None:
        self.polls += 1
        if not self.frames:
            return None
        return [TrunkDetection(stamp=float(self.polls), x=x, y=y) for x, y in self.frames.pop(0)]


def _drain(batch: FrameBatch, polls: int = 20) -> list[tuple[float, float]] | None:
    for _ in range(polls):
        points = batch.poll(HERE)
        if points is not None:
            return points
    return None


def test_frames_that_see_a_trunk_are_not_looked_at_again():
    normal, relaxed = _Frames([[(1.0, 0.5)], [(1.01, 0.5)]]), _Frames([[(2.0, 0.0)], [(2.0, 0.0)]])
    made: list[int] = []

    def make() -> _Frames:
        made.append(1)
        return relaxed

    batch = FrameBatch(normal, 2, 3.0, fallback=make)  # type: ignore[arg-type]
    points = _drain(batch)
    assert points is not None and len(points) == 1 and abs(points[0][0] - 1.005) < 1e-6
    assert not batch.relaxed and relaxed.polls == 0
    assert not made  # the fallback is not even made (a Mask R-CNN's is a second model)


def test_frames_that_see_nothing_are_looked_at_again_relaxed():
    normal, relaxed = _Frames([[], []]), _Frames([[(1.2, 0.9)]] * RELAXED_FRAMES)
    batch = FrameBatch(normal, 2, 3.0, fallback=lambda: relaxed)  # type: ignore[arg-type, return-value]
    assert _drain(batch) == [(1.2, 0.9)]
    assert batch.relaxed and relaxed.polls == RELAXED_FRAMES  # a second look of more frames than the first


def test_the_relaxed_look_keeps_only_what_holds_still_in_every_frame():
    # a trunk at (1.2, 0.9) in every frame; fog picked out at (2.0, 0.5) wandering 6 cm either way (one object, too unsteady); a shadow seen in half the frames
    frames = [[(1.2, 0.9), (2.0 + 0.06 * (-1) ** k, 0.5)] + ([(1.5, -0.5)] if k % 2 else []) for k in range(RELAXED_FRAMES)]
    batch = FrameBatch(_Frames([[], []]), 2, 3.0, fallback=lambda: _Frames(frames))  # type: ignore[arg-type, return-value]
    assert _drain(batch) == [(1.2, 0.9)]


def test_an_object_beyond_range_counts_as_nothing_seen():
    normal, relaxed = _Frames([[(5.0, 0.0)], [(5.0, 0.0)]]), _Frames([[(1.0, 0.9)]] * RELAXED_FRAMES)
    batch = FrameBatch(normal, 2, 3.0, fallback=lambda: relaxed)  # type: ignore[arg-type, return-value]
    assert _drain(batch) == [(1.0, 0.9)]


def test_the_relaxed_look_is_taken_once_and_without_a_fallback_not_at_all():
    batch = FrameBatch(_Frames([[], []]), 2, 3.0, fallback=lambda: _Frames([[]] * 2 * RELAXED_FRAMES))  # type: ignore[arg-type, return-value]
    assert _drain(batch) == [] and batch.relaxed
    plain = FrameBatch(_Frames([[], []]), 2, 3.0)  # type: ignore[arg-type]
    assert _drain(plain) == [] and not plain.relaxed


def _relaxed_looks(blind_margin: float) -> tuple[list[Sighted | Residual], int]:
    py_trees.blackboard.Blackboard.clear()
    robot = make_sim_robot("default_row", "aliengo", seed=4)
    try:
        context = MissionContext(robot=robot)
        relaxed: list[Sighted | Residual] = []
        context.events.subscribe(lambda e: relaxed.append(e) if isinstance(e, (Sighted, Residual)) and e.relaxed else None)
        tree = build_tree(load_tree("vineyard_row", params={**METHODS["ours"], "blind_margin": blind_margin}), context)
        result = Runner(tree, context, rate_hz=10.0, max_time=600.0).run()
        assert result.exit_code == 0 and robot.score().visited == 8
    finally:
        robot.close()
        py_trees.blackboard.Blackboard.clear()
    return relaxed, result.exit_code


@pytest.mark.slow
def test_a_trunk_the_views_edge_cuts_off_is_no_reason_for_a_relaxed_look():
    """Aliengo default_row seed 4: from vine 7 the D435 has vine 8 at its left edge, cut off and dropped by the detector.

    Counted as in view, it made the check at vine 7 and the sighting of vine 8 look
    again relaxed, for nothing (about 2 s); ``blind_margin`` keeps such points out.
    """
    at_the_edge, _ = _relaxed_looks(0.0)
    assert at_the_edge and not any(getattr(e, "seen", False) or getattr(e, "measured", False) for e in at_the_edge)
    inside, _ = _relaxed_looks(0.15)
    assert inside == []
