"""A run's log read back by rosbags (independent reader), by the mcap reader and by our typed queries."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from logs import topics as tp
from logs.reader import open_log
from logs.records import PieceTrack, PlacedPiece, PlacementDecision, Pose, TreeNodeInfo, WorldSnapshot
from logs.sample_run import CUBE_SOLUTION, sample_tree
from logs.writer import open_run_log
from trees.engine.events import StatusChange, TickEvent
from trees.engine.status import Status
from world_model.failures import Failure, FailureCategory, FaultEvent
from world_model.robot.tooling import D435I


def test_rosbags_deserialises_every_message(sample_log: Path) -> None:
    counts: dict[str, int] = {}
    with AnyReader([sample_log]) as reader:
        for conn, _stamp, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            assert msg is not None
        by_topic = {c.topic: c.msgtype for c in reader.connections}
    expected_topics = {t.name for t in tp.ALL_TOPICS} - {tp.COLOR_RAW.name}
    assert set(counts) == expected_topics
    assert by_topic["/joint_states"] == "sensor_msgs/msg/JointState"
    assert by_topic["/soma/tree/status"] == "soma_msgs/msg/NodeStatus"
    # Default joint-state rate 50 Hz over a 30 s run.
    assert 1480 <= counts["/joint_states"] <= 1500
    assert counts["/soma/tree/structure"] == 1


def test_rosbags_sees_ros2_profile_and_latched_qos(sample_log: Path) -> None:
    with AnyReader([sample_log]) as reader:
        conns = {c.topic: c for c in reader.connections}
        [latched] = conns["/tf_static"].ext.offered_qos_profiles
        [volatile] = conns["/joint_states"].ext.offered_qos_profiles
    assert latched.durability.name == "TRANSIENT_LOCAL"  # late joiners get it, as ROS 2 latches
    assert latched.depth == 1
    assert volatile.durability.name == "VOLATILE"
    with open(sample_log, "rb") as f:
        assert make_reader(f).get_header().profile == "ros2"


def test_mcap_reader_decodes_every_message(sample_log: Path) -> None:
    with open(sample_log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        n = sum(1 for _ in reader.iter_decoded_messages())
        assert n == reader.get_summary().statistics.message_count


def test_typed_queries_read_back_what_was_written(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    tree = sample_tree(("V",))
    snap = WorldSnapshot("cube", ((0, 0, 0), (1, 0, 0)), (CUBE_SOLUTION[0],),
                         (PieceTrack("V", "placed", Pose((0.1, 0.2, 0.3), (0.0, 0.0, 0.6, 0.8)), (1e-6,) * 36, 2.5),),
                         {"plan": "none"})
    with open_run_log(path, "unit") as log:
        log.log_tree(tree.nodes)
        log.on_status_change(StatusChange(1, "assemble/piece_V", Status.IDLE, Status.RUNNING, 0.5))
        log.on_status_change(StatusChange(2, "assemble/piece_V/perceive", Status.IDLE, Status.RUNNING, 0.5))
        log.on_status_change(StatusChange(2, "assemble/piece_V/perceive", Status.RUNNING, Status.FAILURE, 1.25))
        assert log.log_world(1.0, snap)
        assert not log.log_world(1.5, snap)  # unchanged: not written again
        log.log_placement(2.0, PlacementDecision("V", 4, (1, 2, 0), "dqn", 77, 0.5, 42, ((77, 0.5), (3, 0.25))))
        log.on_fault(FaultEvent(2.5, "camera_blackout", "camera", {"frames": 3}, "dark"))
        log.on_failure(Failure(3.0, FailureCategory.PERCEPTION, "missed", "assemble/piece_V/perceive", "no V"))
        log.on_tick(TickEvent(1, 3.5, Status.FAILURE))
    with open_log(path) as run:
        assert run.mission == "unit"
        assert run.outcome[0] == "failure"  # from the last root tick
        assert run.tree_structure() == [TreeNodeInfo(n.id, n.parent_id, n.name, n.path, n.type,
                                                     {k: str(v) if isinstance(v, str) else repr(v)
                                                      for k, v in n.params.items()}, n.kind) for n in tree.nodes]
        assert run.statuses_at(1.0) == {1: "RUNNING", 2: "RUNNING"}
        assert run.statuses_at(1.25) == {1: "RUNNING", 2: "FAILURE"}
        assert run.statuses_at(0.4) == {}
        when, back = run.world_at(10.0)
        assert when == pytest.approx(1.0)
        assert back == snap
        assert run.world_at(0.9) is None
        [(t, p)] = run.placements()
        assert t == pytest.approx(2.0) and p.cell == (1, 2, 0) and p.mask_size == 42 and p.candidates[1][0] == 3
        [fault] = run.faults()
        assert fault.fault == "camera_blackout" and fault.params == {"frames": "3"}
        [failure] = run.failures()
        assert failure.category is FailureCategory.PERCEPTION and failure.time == pytest.approx(3.0)
        assert run.count("/soma/world") == 1
        assert run.count("/assembly/markers") == 1


def test_images_and_cloud_keep_their_content(tmp_path: Path) -> None:
    path = tmp_path / "img.mcap"
    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[10:20, 5:30] = (250, 10, 10)
    depth = np.full((48, 64), 0.5, np.float32)
    depth[0, 0] = math.nan
    cloud = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    with open_run_log(path, "img", {"image_format": "png"}) as log:
        assert log.log_camera(0.0, rgb, depth, D435I.intrinsics)
        assert not log.log_camera(0.5, rgb, depth, D435I.intrinsics)  # throttled at 1 Hz
        assert log.log_camera(1.0, rgb, depth, D435I.intrinsics)  # colour again, depth only every 5 s
        assert log.log_map(0.0, cloud)
    with open_log(path) as run:
        assert run.count("/camera/color/image_raw/compressed") == 2 and run.count("/camera/depth/image_raw") == 1
    with AnyReader([path]) as reader:
        msgs = {c.topic: reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages()}
    import cv2  # noqa: PLC0415 - only this test decodes images

    png = cv2.imdecode(np.frombuffer(bytes(msgs["/camera/color/image_raw/compressed"].data), np.uint8),
                       cv2.IMREAD_COLOR)
    assert np.array_equal(png[..., ::-1], rgb)  # PNG is lossless; OpenCV decodes BGR
    d = msgs["/camera/depth/image_raw"]
    assert d.encoding == "16UC1"
    mm = np.frombuffer(bytes(d.data), "<u2").reshape(48, 64)
    assert mm[0, 0] == 0 and mm[1, 1] == 500
    info = msgs["/camera/color/camera_info"]
    assert info.k[0] == D435I.intrinsics.fx and info.width == 640
    pc = msgs["/map"]
    assert pc.width == 2 and np.allclose(np.frombuffer(bytes(pc.data), "<f4").reshape(-1, 3), cloud)


def test_assembly_markers_one_cube_per_placed_cell(tmp_path: Path) -> None:
    path = tmp_path / "m.mcap"
    placed = (CUBE_SOLUTION[0], PlacedPiece("L", 5, CUBE_SOLUTION[1].cells))
    with open_run_log(path, "m") as log:
        log.log_world(0.0, WorldSnapshot("cube", (), placed))
    with AnyReader([path]) as reader:
        [arr] = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages() if
                 c.topic == "/assembly/markers"]
    cubes = [m for m in arr.markers if m.type == 1]
    assert arr.markers[0].action == 3  # DELETEALL first, so a shrinking assembly is drawn right
    assert len(cubes) == 7
    assert {m.text for m in cubes} == {"V", "L"}
    v = [m for m in cubes if m.text == "V"]
    assert v[0].color.r == pytest.approx(0.9) and v[0].scale.x == pytest.approx(0.0245)


@settings(max_examples=25)
@given(st.sets(st.sampled_from(["/soma/tree/status", "/soma/world", "/soma/failure", "/joint_states", "/rosout",
                                "/camera/color/camera_info"]), min_size=1),
       st.floats(0.0, 30.0), st.floats(0.0, 30.0), st.booleans())
def test_indexed_queries_match_the_mcap_reader(sample_log: Path, topics: set[str], a: float, b: float,
                                               reverse: bool) -> None:
    start, end = min(a, b), max(a, b)
    with open_log(sample_log) as log:
        assert log._indexed  # our files have message indexes, so the queries use them
        fast = [(d.topic, d.time, bytes(str(d.msg), "utf-8")) for d in log.messages(topics, start, end, reverse)]
        slow = [(ch.topic, log.seconds(m.log_time), bytes(str(msg), "utf-8"))
                for _s, ch, m, msg in log._reader.iter_decoded_messages(
                    topics=sorted(topics), starting_at=log._ns(start), ending_before=log._ns(end) + 1,
                    reverse=reverse)]
    key = (lambda r: (r[1], r[0])) if not reverse else (lambda r: (-r[1], r[0]))
    assert sorted(fast, key=key) == sorted(slow, key=key) and [r[1] for r in fast] == [r[1] for r in slow]
