"""A real 60 s service session's log, read by two independent readers, and replayed.

The whole cell runs as processes (service, robot simulator, streaming welder with two
presses) for 60 s with ``[log] path`` set. Then mcap's reader with mcap-ros2-support's
decoder and rosbags (its rosbag2/MCAP reader and CDR deserialiser, teleweld_msgs registered
from the .msg text) must both decode every message, with per-topic counts equal to what the
service counted by itself (cycles, frames, presses, events, alarms) and times in order.
The fit runs inline (``fit_worker = "inline"``) so that the switch lands exactly
``fit_delay_cycles`` after its press, as in a replay: the replay with the recorded settings
must give the very bits the service commanded.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from teleweld.robot import DEFAULT_START_POSE
from teleweld.service import parse_config, run_cell
from teleweld.session import compare_sessions, recorded_settings, replay_session
from teleweld.sessionlog import CUSTOM_TYPES, TOPICS, read_session

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import Reader as RosbagsReader  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

DURATION = 60.0
PRESSES = (20.0, 38.0)


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    path = tmp_path_factory.mktemp("service-log") / "session.mcap"
    # The inline fit stops the loop while it computes; on a loaded machine that is longer
    # than the default 0.1 s watchdog and filter dropout, and the cell then rightly refuses
    # the press (the hand was lost while the handover was prepared): under load both presses
    # were refused and no fit was logged. A stall of the test's own making, so the hand may
    # be silent for 2 s before it counts as lost; this test is about the log, not the
    # watchdog (tests/service/test_service_cell.py and tests/cell have the watchdog's).
    config = parse_config(
        {
            "link": {
                "rsi_port": 0,
                "pose_port": 0,
                "footswitch_port": 0,
                "telemetry": False,
                "watchdog_timeout_s": 2.0,
            },
            "filter": {"max_dropout_s": 2.0},
            "controller": {"fit_worker": "inline"},
            "log": {"path": str(path)},
        },
        source="test",
    )
    # the robot starts low enough that the seam's climb stays inside the workspace
    start = (*DEFAULT_START_POSE[:2], 700.0, *DEFAULT_START_POSE[3:])
    result = run_cell(
        config,
        DURATION,
        presses=PRESSES,
        robot_options={"max_late": 10**9, "start_pose": start},
    )
    return path, result.service


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _expected_counts(summary, by_topic):
    frames = summary.pose["accepted"] + summary.pose["rejected"]
    states = [m for _, m in by_topic["/teleweld/state"]]
    hand = sum(bool(m.hand_valid) for m in states)
    return {
        "/teleweld/state": summary.cycles,
        "/teleweld/command": summary.cycles,
        "/teleweld/command/velocity": summary.cycles,
        "/teleweld/hand/filtered": hand,
        "/teleweld/hand/filtered/velocity": hand,
        "/teleweld/camera/frame": frames,
        "/teleweld/hand/raw": frames,
        "/teleweld/footswitch": summary.footswitch["presses"],
        "/teleweld/events": len(summary.events),
        "/teleweld/alarms": len(summary.alarms),
        "/teleweld/fit": sum(e["kind"] == "fit" for e in summary.events),
    }


def _check(by_topic, summary):
    assert set(by_topic) <= set(TOPICS)
    for topic, count in _expected_counts(summary, by_topic).items():
        assert len(by_topic.get(topic, [])) == count, topic
    refusals = [e["message"] for e in summary.events if e["kind"] == "refused"]
    assert summary.footswitch["presses"] == 2 and len(by_topic["/teleweld/fit"]) >= 1, refusals
    seconds = summary.cycles * 0.004
    assert abs(len(by_topic["/diagnostics"]) - seconds) <= 2  # about 1 Hz of cell time
    assert len(by_topic["/teleweld/seam"]) >= seconds - 2
    for topic, items in by_topic.items():
        times = np.array([t for t, _ in items])
        assert np.all(np.diff(times) >= 0), f"{topic}: times out of order"
        for t, msg in items:
            assert _stamp_ns(msg) == t, topic


def test_mcap_ros2_support_decodes_every_message(session):
    path, summary = session
    by_topic = defaultdict(list)
    order = []
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        stats = reader.get_summary().statistics
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert message.publish_time == message.log_time
            by_topic[channel.topic].append((message.log_time, decoded))
            order.append(message.log_time)
    assert stats.message_count == len(order)
    assert np.all(np.diff(order) >= 0), "file order is not time order"
    _check(by_topic, summary)


def test_rosbags_decodes_every_message(session):
    path, summary = session
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in CUSTOM_TYPES.items():
        types.update(get_types_from_msg(text, name.replace("/", "/msg/")))
    store.register(types)
    by_topic = defaultdict(list)
    with RosbagsReader(path) as reader:
        total = reader.message_count
        for connection, timestamp, raw in reader.messages():
            assert connection.msgtype == TOPICS[connection.topic].datatype
            by_topic[connection.topic].append(
                (timestamp, store.deserialize_cdr(raw, connection.msgtype))
            )
    assert total == sum(len(v) for v in by_topic.values())
    _check(by_topic, summary)


def test_a_replay_of_the_service_log_commands_the_same_bits(session, tmp_path):
    path, summary = session
    log = read_session(path)
    assert not log.truncated and summary.log["dropped"] == 0
    run = replay_session(log, recorded_settings(log), tmp_path / "replay.mcap")
    assert run.by == "cycle" and run.cycles == summary.cycles
    again = read_session(tmp_path / "replay.mcap")
    np.testing.assert_array_equal(again.cycles.command, log.cycles.command)
    np.testing.assert_array_equal(again.cycles.state, log.cycles.state)
    comparison = compare_sessions(log, again)
    assert comparison["command"]["identical"]
    assert [s["to"] for s in comparison["replay"]["switches"]] == [
        s["to"] for s in comparison["original"]["switches"]
    ]
