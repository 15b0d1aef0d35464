"""A trial recorded by McapRecorder reads back with rosbags and with mcap-ros2-support,
with the frames, markers, goals and tree status the run produced."""

from __future__ import annotations

import json

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from vinum_bt.errors import VinumError
from vinum_bt.events import Arrived, GoalSent, NodeInfo, NodeStatus, TickEvent, TreeEvent
from vinum_bt.geometry.rowfit import RowFit
from vinum_bt.robot.ros2.record import McapRecorder
from vinum_bt.robot.sim import make_sim_robot
from vinum_bt.robot.trial_topics import TOPICS
from vinum_bt.runner.events import EventStream
from vinum_bt.types import Approach, Pose2D, RowLine, TrunkDetection, VineTrack


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "trial.mcap"
    sim = make_sim_robot("default_row", "hyqreal", seed=0, noise=False)
    recorder = McapRecorder(path, sim, frame_period=0.4)
    events = EventStream()
    events.subscribe(recorder)
    nodes = (NodeInfo("1", None, "Mission", "Mission", "Sequence"), NodeInfo("2", "1", "Go", "Mission/Go", "NavigateTo"))
    events.publish(TreeEvent("row", "row.yaml", nodes))
    goal = Pose2D(1.0, -1.0, 0.0)
    task = sim.navigate(goal)
    events.publish(GoalSent(t=sim.clock.now(), vine_id=1, goal=goal))
    row = RowLine((0.0, 0.0), (1.0, 0.0), inlier_ids=(1, 2, 3))
    seq = 0
    while not task.status().done and seq < 200:
        sim.advance(0.1)
        seq += 1
        tracks = [VineTrack(1, 0.0, 0.0, 3 + seq // 10, 0.02, True), VineTrack(2, 1.0, 0.0, 1, 0.0, False)]
        shown = {
            "tracks": tracks,
            "row": RowFit(row, (row,)),
            "goal": Approach(1, goal, (0.0, 0.0), (0.0, 0.3)),
            "detections": [TrunkDetection(sim.clock.now(), 0.01, 0.0, 0.3)],
            "pose": sim.base_pose(),
        }
        status = (NodeStatus("1", "RUNNING"), NodeStatus("2", "RUNNING", "walking"))
        events.publish(TickEvent(seq, sim.clock.now(), "RUNNING", status, shown))
    events.publish(Arrived(t=sim.clock.now(), vine_id=1, goal=goal, pose=sim.base_pose()))
    recorder.close()
    sim.close()
    assert not events.errors
    return path, seq, recorder.counts


@pytest.mark.slow
def test_recording_reads_back_with_rosbags(recording):
    path, ticks, counts = recording
    with AnyReader([path]) as reader:
        topics = set(reader.topics)
        assert {TOPICS[k][0] for k in ("image", "info", "tf", "tracks", "row", "goals", "achieved", "tree_status", "events", "detections")} <= topics
        msgs: dict[str, list] = {}
        for conn, _t, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    statuses = msgs["/vinum/tree_status"]
    assert len(statuses) == ticks
    last = json.loads(statuses[-1].data)
    assert last["tree"] == "row" and last["nodes"][1]["path"] == "Mission/Go" and last["nodes"][1]["feedback"] == "walking"
    images = msgs["/vinum/camera/image/compressed"]
    assert 2 <= len(images) < ticks / 2  # decimated
    assert images[0].format == "jpeg" and bytes(images[0].data[:2]) == b"\xff\xd8"
    tracks = msgs["/vinum/tracks"]
    assert len(tracks) == counts["tracks"] < ticks  # only when they change
    cylinders = [mk for mk in tracks[-1].markers if mk.ns == "vine_tracks"]
    assert sorted(mk.id for mk in cylinders) == [0, 1]  # marker ids by position; the vine numbers are in the labels
    assert len(msgs["/vinum/row"]) == 1
    goal_arrows = msgs["/vinum/goals"][-1].markers
    assert goal_arrows[-1].pose.position.x == pytest.approx(1.0)
    achieved = msgs["/vinum/achieved"][-1].markers[-1].pose.position
    assert achieved.x == pytest.approx(1.0, abs=0.2)
    names = [json.loads(e.data)["name"] for e in msgs["/vinum/events"]]
    assert names == ["goal_sent", "arrived"]


@pytest.mark.slow
def test_recording_reads_back_with_mcap_ros2_support(recording):
    path, ticks, _ = recording
    seen: dict[str, int] = {}
    first: dict[str, object] = {}
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, ros_msg in reader.iter_decoded_messages():
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            first.setdefault(channel.topic, ros_msg)
    assert seen["/vinum/tree_status"] == ticks
    assert json.loads(first["/vinum/tree_status"].data)["seq"] == 1
    info = first["/vinum/camera/camera_info"]
    assert (info.width, info.height) == (672, 376) and info.k[0] == pytest.approx(350.0)
    assert first["/tf"].transforms[0].header.frame_id == "map"


def test_bad_recording_paths_are_user_errors(tmp_path):
    with pytest.raises(VinumError, match="must end in .mcap"):
        McapRecorder(tmp_path / "trial.bag", robot=None)
    with pytest.raises(VinumError, match="cannot write"):
        McapRecorder(tmp_path / "missing" / "trial.mcap", robot=None)


@pytest.mark.slow
def test_a_raw_trial_replays_through_the_mission_and_detect(tmp_path, capsys):
    """--record-raw keeps every frame raw: the trial replays through vinum run --robot replay and vinum detect --bag."""
    from vinum_bt.cli import main

    bag = tmp_path / "trial.mcap"
    scenario = str(__import__("pathlib").Path(__file__).parent / "fixtures" / "ros2" / "three_vines.yaml")
    assert main(["run", "--scenario", scenario, "--view", "none", "--out", str(tmp_path / "live"), "--record", str(bag), "--record-raw"]) == 0
    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
    assert topics["/zed/zed_node/left/image_rect_color"] == "sensor_msgs/msg/Image"
    assert topics["/zed/zed_node/depth/depth_registered"] == "sensor_msgs/msg/Image"
    capsys.readouterr()
    assert main(["detect", "--bag", str(bag)]) == 0
    assert "3 vines confirmed" in capsys.readouterr().out
    # the replayed mission walks the recorded robot's path: it finds the same three vines and
    # every goal it sends is one the recorded robot reached
    assert main(["run", "--robot", "replay", "--bag", str(bag), "--view", "none", "--out", str(tmp_path / "replay")]) == 0
    report = json.loads((tmp_path / "replay" / "report.json").read_text())
    assert report["status"] == "SUCCESS" and report["summary"]["vines"] == 3


def test_record_raw_needs_record(tmp_path, capsys):
    from vinum_bt.cli import main

    assert main(["run", "--record-raw", "--view", "none", "--out", str(tmp_path)]) == 2
    assert "--record-raw needs --record" in capsys.readouterr().err
