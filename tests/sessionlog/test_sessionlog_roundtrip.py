"""A 60 s session written by SessionLogWriter, read back by two independent readers.

mcap's own reader with mcap-ros2-support's CDR decoder, and rosbags (its rosbag2/MCAP reader
and CDR deserialiser, standard types from its own ROS 2 Humble store, teleweld_msgs
registered from the same .msg text): every message decodes, each topic has the count the
closed-form session implies, times are in order, and the values equal the closed forms.
"""

from __future__ import annotations

import itertools
from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from teleweld.sessionlog import CUSTOM_TYPES, DEFAULT_CHUNK_SIZE, STANDARD_TYPES, TOPICS

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import Reader as RosbagsReader  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

N_CYCLES = 15000
N_HAND = 15000 - 250  # lost from 50 s to 51 s
EXPECTED = {
    "/teleweld/camera/frame": 3000,
    "/teleweld/hand/raw": 3000,
    "/teleweld/hand/filtered": N_HAND,
    "/teleweld/hand/filtered/velocity": N_HAND,
    "/teleweld/command": N_CYCLES,
    "/teleweld/command/velocity": N_CYCLES,
    "/teleweld/state": N_CYCLES,
    "/teleweld/footswitch": 2,
    "/teleweld/events": 3,
    "/teleweld/alarms": 3,
    "/teleweld/fit": 1,
    "/diagnostics": 60,
}


def _ns(t):
    return np.round(np.asarray(t) * 1e9).astype(np.int64)


def _quaternions(poses):
    return Rotation.from_euler("ZYX", poses[:, 3:6], degrees=True).as_quat()


def _same_rotation(q, truth):
    # q and -q are the same rotation
    return np.minimum(np.abs(q - truth).max(axis=1), np.abs(q + truth).max(axis=1))


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _check_topics(by_topic, synthetic):
    """Counts, order and values of decoded messages, whatever decoder made them."""
    for topic, count in EXPECTED.items():
        assert len(by_topic[topic]) == count, topic
    assert set(by_topic) <= set(TOPICS)
    for topic, items in by_topic.items():
        log_times = np.array([lt for lt, _, _ in items])
        assert np.all(np.diff(log_times) > 0), f"{topic} times not increasing"
        for log_time, publish_time, msg in items:
            if hasattr(msg, "header"):
                assert _stamp_ns(msg) == log_time == publish_time
    s = synthetic
    # command: PoseStamped in metres and the quaternion of the KUKA angles
    cmd = [m for _, _, m in by_topic["/teleweld/command"]]
    assert [m.header.frame_id for m in cmd[:1]] == ["robot_base"]
    pos = np.array([(m.pose.position.x, m.pose.position.y, m.pose.position.z) for m in cmd])
    np.testing.assert_allclose(pos, s.command[:, :3] / 1000, rtol=0, atol=1e-15)
    q = np.array(
        [
            (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w)
            for m in cmd
        ]
    )
    assert _same_rotation(q, _quaternions(s.command)).max() < 1e-12
    np.testing.assert_array_equal(
        np.array([lt for lt, _, _ in by_topic["/teleweld/command"]]), _ns(s.cycle_t)
    )
    # filtered hand: only where the hand was valid
    hand_t = np.array([lt for lt, _, _ in by_topic["/teleweld/hand/filtered"]])
    np.testing.assert_array_equal(hand_t, _ns(s.cycle_t[s.hand_valid]))
    hand = [m for _, _, m in by_topic["/teleweld/hand/filtered"]]
    np.testing.assert_allclose(
        [m.pose.position.y for m in hand], s.hand[s.hand_valid, 1] / 1000, rtol=0, atol=1e-15
    )
    # velocities: linear in m/s
    vel = [m for _, _, m in by_topic["/teleweld/command/velocity"]]
    np.testing.assert_allclose(
        [(m.twist.linear.x, m.twist.linear.y, m.twist.linear.z) for m in vel],
        s.command_rate[:, :3] / 1000,
        rtol=0,
        atol=1e-15,
    )
    # state per cycle
    states = [m for _, _, m in by_topic["/teleweld/state"]]
    assert [m.state for m in states] == list(s.state)
    assert [m.cycle for m in states] == list(range(N_CYCLES))
    assert [bool(m.hand_valid) for m in states] == list(s.hand_valid)
    codes = {"tracking": 0, "extrapolating": 1, "resuming": 2}
    assert [m.state_code for m in states] == [codes[x] for x in s.state]
    margin = np.array([m.margin_mm for m in states])
    np.testing.assert_array_equal(margin[s.hand_valid], s.margin[s.hand_valid])
    np.testing.assert_array_equal([m.compute_us for m in states], s.compute_us)
    assert np.all(np.isnan(margin[~s.hand_valid]))
    # raw frames, exact
    frames = [m for _, _, m in by_topic["/teleweld/camera/frame"]]
    np.testing.assert_array_equal([(m.x, m.y, m.z, m.a, m.b, m.c) for m in frames], s.frame_pose)
    np.testing.assert_array_equal([m.sender_time for m in frames], s.frame_sender)
    assert [m.seq for m in frames] == list(range(3000))
    np.testing.assert_array_equal(
        [lt for lt, _, _ in by_topic["/teleweld/camera/frame"]], _ns(s.frame_t)
    )
    # presses, events, alarms, fit, diagnostics
    assert [lt for lt, _, _ in by_topic["/teleweld/footswitch"]] == list(_ns(s.press_t))
    assert [m.source for _, _, m in by_topic["/teleweld/footswitch"]] == ["pedal", "pedal"]
    assert [(lt, m.kind) for lt, _, m in by_topic["/teleweld/events"]] == [
        (int(_ns(t)), "state") for t, _ in s.state_changes
    ]
    assert [lt for lt, _, _ in by_topic["/teleweld/alarms"]] == list(_ns(s.alarm_t))
    (fit,) = [m for _, _, m in by_topic["/teleweld/fit"]]
    assert (fit.method, fit.mode, list(fit.axes)) == ("teleweld", "pattern", ["y", "z"])
    assert fit.period_s == 1 / 1.1 and fit.confidence == 0.93 and fit.fit_ms == 12.5
    diagnostics = [m for _, _, m in by_topic["/diagnostics"]]
    assert [st.name for st in diagnostics[3].status] == [
        "teleweld: robot link",
        "teleweld: filter",
    ]
    assert [st.level for st in diagnostics[3].status] in ([0, 1], [b"\x00", b"\x01"])
    assert {kv.key: kv.value for kv in diagnostics[3].status[0].values} == {
        "packets": "750",
        "late": "0",
    }


def test_mcap_ros2_decoder_reads_every_message(written_log, synthetic):
    path, _ = written_log
    by_topic = defaultdict(list)
    order = []
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert reader.get_header().profile == "ros2"
        # the index: chunks of bounded size, statistics that count every message
        chunks = summary.chunk_indexes
        assert len(chunks) > 1
        assert max(c.uncompressed_size for c in chunks) <= DEFAULT_CHUNK_SIZE + 4096
        stats = summary.statistics
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert schema.name == TOPICS[channel.topic].datatype
            by_topic[channel.topic].append((message.log_time, message.publish_time, decoded))
            order.append(message.log_time)
    assert np.all(np.diff(order) >= 0), "file order is not time order"
    assert stats.message_count == len(order)
    assert stats.message_start_time == order[0] and stats.message_end_time == order[-1]
    _check_topics({k: v for k, v in by_topic.items() if k != "/teleweld/seam"}, synthetic)
    # the seam: line strips whose points lie on the commanded path, each starting where the
    # previous one ended
    seam = [m for _, _, m in by_topic["/teleweld/seam"]]
    assert len(seam) >= 59
    assert [m.id for m in seam] == list(range(len(seam)))
    points = np.array([(p.x, p.y, p.z) for m in seam for p in m.points])
    truth = synthetic.command[:, :3] / 1000
    nearest, _ = cKDTree(truth).query(points)
    assert nearest.max() < 1e-12
    for before, after in itertools.pairwise(seam):
        assert (before.points[-1].x, before.points[-1].z) == (after.points[0].x, after.points[0].z)
    assert all(m.type == 4 and m.header.frame_id == "robot_base" for m in seam)


def _rosbags_store():
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in CUSTOM_TYPES.items():
        types.update(get_types_from_msg(text, name.replace("/", "/msg/")))
    store.register(types)
    return store


def test_rosbags_reads_every_message(written_log, synthetic):
    path, _ = written_log
    store = _rosbags_store()
    by_topic = defaultdict(list)
    with RosbagsReader(path) as reader:
        total = reader.message_count
        for connection, timestamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, connection.msgtype)
            assert connection.msgtype == TOPICS[connection.topic].datatype
            by_topic[connection.topic].append((timestamp, timestamp, msg))
    assert total == sum(len(v) for v in by_topic.values())
    seam = by_topic.pop("/teleweld/seam")
    assert len(seam) >= 59
    _check_topics(by_topic, synthetic)


def test_standard_definitions_match_ros2_humble():
    """Our text of each standard type has the fields of ROS 2 Humble, as rosbags knows them."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    for name, text in STANDARD_TYPES.items():
        full = name.replace("/", "/msg/")
        ours = get_types_from_msg(text, full)[full]
        assert ours[1] == store.fielddefs[full][1], name
        assert sorted(ours[0]) == sorted(store.fielddefs[full][0]), name
