"""A simulated run recorded to a rosbag2 and replayed gives the same vine tracks as the
live run (within 1 cm), in both robots' camera encodings."""

from __future__ import annotations

import pytest

from vinum_bt.geometry.offline import find_vines
from vinum_bt.perception.pipeline import make_detector
from vinum_bt.robot.replay import make_replay_robot
from vinum_bt.robot.ros2.config import load_ros2_config
from vinum_bt.robot.ros2.simbag import write_sim_bag
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.types import Pose2D

pytestmark = pytest.mark.slow  # whole simulated trials written to bags


@pytest.mark.parametrize(("robot", "storage"), [("hyqreal", "mcap"), ("aliengo", "sqlite3")])
def test_replayed_sim_bag_gives_the_live_vine_tracks(tmp_path, robot, storage):
    sim = make_sim_robot("default_row", robot, seed=1, noise=False)
    start = sim.base_pose()
    waypoints = [Pose2D(start.x + 4.0, start.y, start.yaw)]
    live_frames = []
    bag = write_sim_bag(sim, tmp_path / "run", waypoints, load_ros2_config(robot), storage=storage, progress=False, on_frame=live_frames.append)
    sim.close()
    detector = make_detector("bark")
    live = find_vines(live_frames, detector)
    replay = make_replay_robot(bag, sim.profile)
    replayed = find_vines(replay.frames(), detector)
    replay.close()

    assert replayed.frames == live.frames > 5
    assert len(live.confirmed) >= 2, "the walk should see at least two vines"
    assert [t.id for t in replayed.tracks] == [t.id for t in live.tracks]
    for a, b in zip(replayed.tracks, live.tracks):
        assert a.hits == b.hits
        assert abs(a.x - b.x) < 0.01 and abs(a.y - b.y) < 0.01


def test_vinum_detect_prints_and_plots_the_vines_of_a_bag(tmp_path, capsys):
    from vinum_bt.cli import main

    sim = make_sim_robot("default_row", "hyqreal", seed=2, noise=False)
    start = sim.base_pose()
    bag = write_sim_bag(sim, tmp_path / "walk", [Pose2D(start.x + 3.0, start.y, start.yaw)], load_ros2_config("hyqreal"), progress=False)
    sim.close()
    plot = tmp_path / "vines.png"
    assert main(["detect", "--bag", str(bag), "--profile", "hyqreal", "-o", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "vines confirmed" in out and "vine   1" in out
    assert plot.stat().st_size > 1000
    assert main(["detect", "--bag", str(tmp_path / "nope"), "--profile", "hyqreal"]) == 2
    assert "bag not found" in capsys.readouterr().err
