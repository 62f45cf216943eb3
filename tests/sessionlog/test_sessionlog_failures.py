"""A killed writer leaves a readable file; a full disk or a bad path never reaches the caller."""

from __future__ import annotations

import errno
import io
import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from teleweld.sessionlog import SessionLogSink, SessionLogWriter, read_session

# The child's session: cycle k at t = 4 ms · k, command x = 0.01 k, y = 100 sin(2π t).
CHILD = textwrap.dedent(
    """
    import math, sys, time
    from teleweld.sessionlog import SessionLogWriter

    writer = SessionLogWriter.open(sys.argv[1], chunk_size=16384, flush_interval_s=3600)
    k = 0
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        t = 0.004 * k
        writer.write_cycle(t, cycle=k, state="tracking",
                           command=[0.01 * k, 100 * math.sin(2 * math.pi * t), 0, 0, 0, 0])
        if k % 5 == 0:
            writer.write_frame(t, [1.0 * k, 0, 0, 0, 0, 0], sender_time=t, seq=k // 5)
        k += 1
        if k % 500 == 0:
            writer.flush()
            print(k, flush=True)
    """
)


def _truth(n: int) -> np.ndarray:
    k = np.arange(n)
    return np.column_stack([0.01 * k, 100 * np.sin(2 * np.pi * 0.004 * k), np.zeros((n, 4))])


def test_sigkilled_writer_leaves_a_file_readable_to_its_last_flush(tmp_path):
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True
    )
    try:
        flushed = 0
        while flushed < 2000:
            line = child.stdout.readline()
            assert line, f"the writer stopped early (exit {child.poll()})"
            flushed = int(line)
        os.kill(child.pid, signal.SIGKILL)  # mid-session: it goes on writing 16 kB chunks
        assert child.wait(timeout=60) == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
        child.stdout.close()
    log = read_session(path)
    assert log.truncated and log.problem
    n = log.cycles.t.size
    assert n >= flushed
    # what was read is a prefix of the session, every value as written
    np.testing.assert_array_equal(log.cycles.cycle, np.arange(n))
    np.testing.assert_allclose(log.cycles.t, 0.004 * np.arange(n), rtol=0, atol=1e-9)
    np.testing.assert_allclose(log.cycles.command, _truth(n), rtol=0, atol=1e-9)
    assert not np.isnan(log.cycles.command).any()  # no cycle lost its command
    assert log.frames.t.size >= flushed // 5
    np.testing.assert_array_equal(log.frames.seq, np.arange(log.frames.t.size))


class _DiskThatFills(io.RawIOBase):
    """A file that takes ``room`` bytes and then fails with ENOSPC, like a full disk."""

    def __init__(self, path: Path, room: int) -> None:
        self._file = path.open("wb")
        self._room = room

    def writable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._file.seek(offset, whence)

    def write(self, data) -> int:
        if len(data) > self._room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._room -= len(data)
        return self._file.write(data)

    def close(self) -> None:
        self._file.close()
        super().close()


def test_disk_full_mid_session_sets_the_error_and_never_raises(tmp_path, synthetic):
    path = tmp_path / "full.mcap"
    reasons = []
    writer = SessionLogWriter(
        io.BufferedWriter(_DiskThatFills(path, 400_000)),
        path=str(path),
        chunk_size=32768,
        on_error=reasons.append,
    )
    synthetic.write(writer)  # must not raise
    writer.close()
    assert writer.failed
    assert reasons == [writer.error]
    assert "No space left on device" in writer.error and str(path) in writer.error
    assert writer.dropped > 0
    log = read_session(path)
    assert log.truncated
    n = log.cycles.t.size
    assert 0 < n < synthetic.cycle_t.size
    np.testing.assert_array_equal(log.cycles.state, synthetic.state[:n])
    np.testing.assert_allclose(log.cycles.command, synthetic.command[:n], rtol=0, atol=1e-9)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_dev_full_fails_at_once_without_raising():
    reasons = []
    writer = SessionLogWriter.open("/dev/full", on_error=reasons.append)
    assert writer.failed and "No space left on device" in writer.error
    writer.write_cycle(1.0, cycle=0, state="tracking", command=[0.0] * 6)
    writer.write_event(1.0, kind="state", message="x")
    writer.flush()
    writer.close()
    assert writer.dropped == 2
    assert reasons == [writer.error]


def test_unwritable_path_fails_without_raising(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")

    def hook(reason: str) -> None:
        raise RuntimeError("a broken hook must not reach the caller either")

    writer = SessionLogWriter.open(blocker / "session.mcap", on_error=hook)
    assert writer.failed and str(blocker / "session.mcap") in writer.error
    writer.write_frame(0.1, [0.0] * 6, sender_time=0.0, seq=0)
    writer.close()
    assert writer.dropped == 1
    sink = SessionLogSink.open(blocker / "other.mcap")
    sink.write_cycle(0.1, cycle=0, state="tracking", command=[0.0] * 6)
    sink.close()
    assert sink.failed and "other.mcap" in sink.error


def test_bad_records_are_counted_and_the_log_goes_on(tmp_path):
    path = tmp_path / "bad.mcap"
    writer = SessionLogWriter.open(path)
    writer.write_cycle(0.004, cycle=1, state="tracking", command=[1.0] * 6)
    writer.write_cycle(-1.0, cycle=2, state="tracking", command=[1.0] * 6)  # negative time
    writer.write_cycle(math.nan, cycle=3, state="tracking", command=[1.0] * 6)
    writer.write_cycle(0.008, cycle=4, state="tracking", command=[1.0] * 5)  # 5 values
    writer.write_event(0.01, kind="state", message="ok", details={"x": object()})  # str()'d
    writer.write_cycle(0.012, cycle=5, state="tracking", command=[2.0] * 6)
    writer.close()
    assert not writer.failed
    assert writer.rejected == 3 and "write_cycle" in writer.last_rejection
    log = read_session(path)
    np.testing.assert_array_equal(log.cycles.cycle, [1, 5])
    assert log.events[0].message == "ok"


def test_bad_options_are_named(tmp_path):
    with pytest.raises(ValueError, match="chunk_size must be positive, got 0"):
        SessionLogWriter.open(tmp_path / "a.mcap", chunk_size=0)
    with pytest.raises(ValueError, match="compression must be one of zstd, lz4, none"):
        SessionLogWriter.open(tmp_path / "b.mcap", compression="gzip")
    with pytest.raises(ValueError, match="capacity must be positive"):
        SessionLogSink(SessionLogWriter(None, error="unused"), capacity=0)
