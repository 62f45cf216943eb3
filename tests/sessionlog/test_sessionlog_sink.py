"""SessionLogSink: records handed over from a loop reach the file; a full queue drops, counted."""

from __future__ import annotations

import time

import numpy as np

from teleweld.sessionlog import SessionLogSink, SessionLogWriter, read_session


def test_a_whole_session_through_the_sink(tmp_path, synthetic):
    path = tmp_path / "sink.mcap"
    sink = SessionLogSink.open(path, poll_interval_s=0.005)
    synthetic.write(sink)
    sink.close()
    assert sink.dropped == 0 and not sink.failed and sink.queued == 0
    log = read_session(path)
    assert not log.truncated
    np.testing.assert_array_equal(log.cycles.state, synthetic.state)
    np.testing.assert_allclose(log.cycles.command, synthetic.command, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(log.frames.poses, synthetic.frame_pose)
    assert len(log.events) == 3 and len(log.alarms) == 3 and len(log.fits) == 1
    assert len(log.diagnostics) == 60 and log.presses.t.size == 2


def test_a_full_queue_drops_the_newest_and_counts_them(tmp_path):
    path = tmp_path / "dropped.mcap"
    sink = SessionLogSink(SessionLogWriter.open(path), capacity=100)  # thread not started
    for k in range(150):
        sink.write_cycle(0.004 * k, cycle=k, state="tracking", command=[float(k)] * 6)
    assert sink.dropped == 50 and sink.queued == 100 and sink.high_water == 100
    sink.close()  # writes what is queued
    log = read_session(path)
    np.testing.assert_array_equal(log.cycles.cycle, np.arange(100))


def test_arrays_are_copied_when_handed_over(tmp_path):
    """The loop may reuse its output arrays: the log keeps the value at hand-over time."""
    path = tmp_path / "copied.mcap"
    sink = SessionLogSink(SessionLogWriter.open(path))
    command = np.zeros(6)
    for k in range(10):
        command[:] = k
        sink.write_cycle(0.004 * k, cycle=k, state="tracking", command=command, hand=command)
    sink.close()
    log = read_session(path)
    np.testing.assert_allclose(log.cycles.command[:, 0], np.arange(10), rtol=0, atol=1e-12)
    np.testing.assert_allclose(log.cycles.hand[:, 1], np.arange(10), rtol=0, atol=1e-12)


def test_an_idle_loop_still_gets_its_records_flushed(tmp_path):
    """The thread flushes on the interval even when no new record comes."""
    path = tmp_path / "idle.mcap"
    sink = SessionLogSink.open(path, flush_interval_s=0.05, poll_interval_s=0.005)
    for k in range(10):
        sink.write_cycle(0.004 * k, cycle=k, state="tracking", command=[float(k)] * 6)
    deadline = time.monotonic() + 60.0  # a generous bound, not a speed requirement
    cycles = 0
    while cycles < 10 and time.monotonic() < deadline:
        time.sleep(0.02)
        cycles = read_session(path).cycles.t.size
    sink.close()
    assert cycles == 10
