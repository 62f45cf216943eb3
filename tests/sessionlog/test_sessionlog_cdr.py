"""The reader's fast path for per-cycle poses and twists agrees with mcap-ros2-support."""

from __future__ import annotations

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from teleweld.sessionlog import read_session, schema_text
from teleweld.sessionlog._cdr import stamped_doubles


def _payloads_and_decoded(path, topic):
    payloads, decoded = [], []
    with open(path, "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for _, _, message, msg in reader.iter_decoded_messages(topics=[topic]):
            payloads.append(message.data)
            decoded.append(msg)
    return payloads, decoded


def test_fast_path_equals_the_decoder(written_log):
    path, _ = written_log
    payloads, decoded = _payloads_and_decoded(path, "/teleweld/command")
    ns, values = stamped_doubles(payloads, 7)
    truth = np.array(
        [
            (m.pose.position.x, m.pose.position.y, m.pose.position.z, m.pose.orientation.x,
             m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w)
            for m in decoded
        ]
    )  # fmt: skip
    np.testing.assert_array_equal(values, truth)
    stamps = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in decoded]
    np.testing.assert_array_equal(ns, stamps)
    payloads, decoded = _payloads_and_decoded(path, "/teleweld/hand/filtered/velocity")
    _, values = stamped_doubles(payloads, 6)
    np.testing.assert_array_equal(values[:, 5], [m.twist.angular.z for m in decoded])


def test_mixed_layouts_fall_back_to_the_decoder(tmp_path):
    """A file from another writer, frame_id changing per message, still reads right."""
    path = tmp_path / "other.mcap"
    with open(path, "wb") as handle:
        writer = Ros2Writer(handle)
        pose = writer.register_msgdef(
            "geometry_msgs/msg/PoseStamped", schema_text("geometry_msgs/PoseStamped")
        )
        state = writer.register_msgdef(
            "teleweld_msgs/msg/State", schema_text("teleweld_msgs/State")
        )
        for k in range(20):
            t = 1_000_000_000 + 4_000_000 * k
            stamp = {"sec": t // 10**9, "nanosec": t % 10**9}
            frame = "robot_base" if k % 2 else "r"  # two layouts
            writer.write_message(
                "/teleweld/command",
                pose,
                {
                    "header": {"stamp": stamp, "frame_id": frame},
                    "pose": {
                        "position": {"x": 0.001 * k, "y": 0.0, "z": 0.0},
                        "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                    },
                },
                log_time=t,
            )
            writer.write_message(
                "/teleweld/state",
                state,
                {
                    "header": {"stamp": stamp, "frame_id": ""},
                    "cycle": k,
                    "state": "tracking",
                    "state_code": 0,
                    "hand_valid": False,
                    "margin_mm": float("nan"),
                    "near_edge": False,
                    "compute_us": 10.0,
                },
                log_time=t,
            )
        writer.finish()
    payloads, _ = _payloads_and_decoded(path, "/teleweld/command")
    assert stamped_doubles(payloads, 7) is None
    log = read_session(path)
    np.testing.assert_allclose(log.cycles.command[:, 0], np.arange(20), rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.cycles.command[:, 3:], 0.0, atol=1e-12)
    assert log.counts["/teleweld/command"] == 20


def test_foreign_topics_and_types_are_skipped_and_counted(tmp_path):
    """A recording with more in it (or a known topic name of another type) still reads."""
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as handle:
        writer = Ros2Writer(handle)
        pose = writer.register_msgdef(
            "geometry_msgs/msg/PoseStamped", schema_text("geometry_msgs/PoseStamped")
        )
        message = {
            "header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "x"},
            "pose": {
                "position": {"x": 1.0, "y": 2.0, "z": 3.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            },
        }
        for k in range(3):
            writer.write_message("/teleweld/state", pose, message, log_time=10**9 + k)
            writer.write_message("/tf_like", pose, message, log_time=10**9 + k)
        writer.write_message("/teleweld/command", pose, message, log_time=2 * 10**9)
        writer.finish()
    log = read_session(path)
    assert log.ignored == {"/teleweld/state": 3, "/tf_like": 3}
    assert log.counts["/teleweld/state"] == 0 and log.counts["/teleweld/command"] == 1
    assert log.cycles.t.size == 0 and not log.truncated
