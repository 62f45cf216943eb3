"""The robot session's bookkeeping on a fake clock, and the limiter's lost-reply rule.

Truths by construction: packets whose arrival times and IPOCs are given, so the lock, the
sessions, the Delay rule and the time each packet gets follow from the rules' own words
(docs in :mod:`teleweld.service._robotsession`), and every offset the limiter lets out is
checked against every offset the robot may hold.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleweld.robot import CorrectionLimiter, CorrectionLimits
from teleweld.service._robotsession import DELAY_RESYNC, RobotSession

MS = 1_000_000
ROBOT, OTHER = ("127.0.0.1", 5000), ("127.0.0.1", 6000)


def locked(**kwargs) -> RobotSession:
    session = RobotSession(**kwargs)
    for k in range(3):
        done = session.offer(ROBOT, 100 + 4 * k, 4 * k * MS)
    assert done
    return session


def test_handshake_needs_consecutive_advancing_packets_of_one_sender():
    session = RobotSession()
    assert session.classify(OTHER) is None and session.classify(ROBOT) is None
    assert not session.offer(OTHER, 7, 0)
    assert not session.offer(ROBOT, 100, 1 * MS)
    assert not session.offer(ROBOT, 100, 2 * MS)  # IPOC did not advance: starts again
    assert not session.offer(OTHER, 3, 3 * MS)  # IPOC went back: starts again
    assert not session.offer(ROBOT, 104, 4 * MS)
    assert session.offer(ROBOT, 108, 8 * MS)
    assert session.locked == ROBOT and session.ipoc_step == 4 and session.session == 1
    assert session.classify(ROBOT) is True and session.classify(OTHER) is False
    assert "robot locked at 127.0.0.1:5000" in session.lock_text()


def test_a_configured_robot_locks_on_its_first_packet_and_nobody_else_can():
    session = RobotSession(robot=("127.0.0.1", 0))
    assert session.classify(("127.0.0.2", 5000)) is False
    assert session.classify(ROBOT) is None
    assert session.offer(ROBOT, 0, 0)


def test_the_foreign_table_is_bounded():
    session = locked()
    for port in range(1000):
        session.count_foreign(("10.0.0.1", port))
    assert len(session.foreign) == 65 and session.foreign["other"] == 1000 - 64
    assert session.foreign_packets == 1000


def test_an_honest_robot_gets_its_own_clock_exactly():
    session = locked()
    times = []
    for k in range(3, 500):
        jitter = MS if k % 2 else -MS // 2  # arrival jitter of +1 / -0.5 ms
        times.append(session.advance(100 + 4 * k, 4 * k * MS + jitter).t)
    assert times == pytest.approx(0.004 * (1 + np.arange(1, 498)))


def test_a_fast_sender_gets_real_time():
    session = locked()
    for k in range(3, 2000):  # every 2.76 ms, claiming 4 ms
        step = session.advance(100 + 4 * k, round(8 * MS + (k - 2) * 2.76 * MS))
    wall = (1997 * 2.76) / 1e3
    # the offset may fall by 1 % of the elapsed time, plus two cycles of slack
    assert step.t <= 0.004 + wall * 1.01 + 0.008 + 1e-9
    assert "the robot sends every 2.76 ms, the configured cycle is 4 ms" in session.cycle_alarm()


def test_queued_packets_read_back_to_back_are_no_fast_robot():
    # A robot on its 4 ms cycle whose packets a stalled host read late: every 0.5 s the
    # service is held off for 100 ms and then reads the 25 packets queued meanwhile back to
    # back (50 us apart). Over any second the robot still sends every 4 ms, and the alarm
    # must say nothing; a running mean of the intervals fell to 2.6 ms and cried wolf.
    session = locked()
    t_ns = 8 * MS
    for k in range(3, 1500):
        if k % 125 < 25:  # queued behind a stall of the reader
            t_ns = 4 * (k - k % 125) * MS + 100 * MS + (k % 125) * 50_000
        else:
            t_ns = 4 * k * MS
        session.advance(100 + 4 * k, t_ns)
        if k % 64 == 0:
            assert session.cycle_alarm() == "", k
    assert session.cycle_estimate == pytest.approx(0.004, rel=0.01)


def test_sender_stalls_on_a_4_ms_cycle_are_no_other_cycle():
    # A 4 ms robot (arrivals 1.5 ms early and late in turn, one packet in 100 lost) whose
    # sender stalls twice and goes on with its next IPOC, no catch-up: 0.3 s, below the
    # 0.5 s timeout, adds 0.3 s to the 512 steps' 2.048 s (15 %, under the 20 %); 0.9 s is
    # beyond it, a resumed session, not a cycle. Nothing else is off the 4 ms grid.
    session = locked(timeout_s=0.5)
    shift = 0
    for k in range(3, 4000):
        shift += {1550: 300, 2550: 900}.get(k, 0) * MS
        if k % 100 == 0:
            continue  # lost on the way
        jitter = 3 * MS // 2 if k % 2 else -3 * MS // 2
        session.advance(100 + 4 * k, 4 * k * MS + shift + jitter, 0)
        if k % 64 == 0:
            assert session.cycle_alarm() == "", k
    assert session.resumed == 1
    assert session.cycle_estimate == pytest.approx(0.004, rel=0.01)


def test_a_robot_slower_on_average_is_named_with_its_cycle():
    # IPOC +4 per packet, but the packets come 4, 4, 4 and 20 ms apart: 32 ms per four
    # steps, 8 ms per step, twice the configured cycle. The typical interval (4 ms, the
    # median) is no measure of that; the steps' time is.
    session = locked()
    t_ns = 8 * MS
    for k in range(3, 1000):
        t_ns += (20 if k % 4 == 3 else 4) * MS
        session.advance(100 + 4 * k, t_ns)
    assert "the robot sends every 8.00 ms, the configured cycle is 4 ms" in session.cycle_alarm()


@pytest.mark.parametrize(
    ("ipoc", "t_ns", "why"),
    [
        (700, 600 * MS, "silent for 592 ms"),  # a KUKA's IPOC clock ran on: a restart
        (0, 600 * MS, "IPOC went from 108 to 0"),
        (108 + 4000, 600 * MS, "IPOC jumped by 4000"),
    ],
)
def test_only_a_silence_beyond_the_robots_late_limit_starts_a_new_session(ipoc, t_ns, why):
    """0.5 s > KUKA's 100 late replies x 4 ms: a robot that silent has stopped RSI."""
    session = locked()
    step = session.advance(ipoc, t_ns)
    assert why in step.new_session and session.session == 2


@pytest.mark.parametrize(("ipoc", "t_ns"), [(0, 12 * MS), (108 + 4000, 12 * MS), (96, 12 * MS)])
def test_an_ipoc_out_of_sequence_without_silence_continues_the_session(ipoc, t_ns):
    """A robot still running RSI holds its correction: a new session (zero) would jump."""
    session = locked()
    before = session.step.t
    step = session.advance(ipoc, t_ns)
    assert step.new_session == "" and session.session == 1
    assert session.out_of_sequence == 1
    assert step.t == pytest.approx(before + 0.004)  # one cycle on, not the IPOC's jump
    step = session.advance(ipoc + 4, t_ns + 4 * MS)  # and the robot goes on from there
    assert step.new_session == "" and session.out_of_sequence == 1


def test_delay_is_a_bounded_monotonic_counter():
    session = locked()
    assert session.delay(5, 1) == 0  # the first value is the baseline
    assert session.delay(6, 1) == 1
    assert session.delay(10**18, 1) is None  # more late replies than cycles: refused
    assert session.delay(8, 2) == 2  # still counted from 6
    assert session.delay(0, 1) is None  # one lower value: refused, not a new baseline
    assert session.delay(8, 1) == 0 and session.last_delay == 8  # the count goes on


def test_a_count_that_started_again_is_believed_after_delay_resync_packets():
    session = locked()
    session.delay(40, 1)
    got = [session.delay(v, 1) for v in range(DELAY_RESYNC)]  # 0, 1, 2, ... from 0
    assert got[:-1] == [None] * (DELAY_RESYNC - 1)
    assert got[-1] == 1 and session.last_delay == DELAY_RESYNC - 1
    assert session.delay(DELAY_RESYNC, 1) == 1 and session.delay_resyncs == 1


def test_an_odd_value_among_genuine_ones_never_becomes_the_count():
    session = locked()
    session.delay(5, 1)
    for k in range(100):  # D=0 every third packet, the genuine count stays at 5
        assert session.delay(0 if k % 3 == 0 else 5, 1) == (None if k % 3 == 0 else 0)
    assert session.last_delay == 5 and session.delay_resyncs == 0


@pytest.mark.parametrize(
    ("ipoc", "delay", "why"),
    [
        (112, 5, "its IPOC went on by one step"),  # the sender's clock stood still
        (108 + 600, 5 + 150, "its late count went on from 5 to 155"),  # RSI ran on, late
    ],
)
def test_a_robot_still_in_its_session_after_a_silence_keeps_it(ipoc, delay, why):
    session = locked()
    session.delay(5, 1)
    step = session.advance(ipoc, 600 * MS, delay)
    assert step.new_session == "" and session.session == 1 and why in step.resumed
    assert session.delay(delay, step.cycles) == delay - 5  # its late count is believed


def test_a_restarted_robot_after_a_silence_gets_a_new_session():
    session = locked()
    session.delay(5, 1)
    step = session.advance(108 + 600, 600 * MS, 0)  # IPOC clock ran on, the count reset
    assert "silent for 592 ms" in step.new_session and step.resumed == ""


def test_ipoc_counting_cycles_is_not_a_gap():
    session = RobotSession()
    for k in range(3):
        session.offer(ROBOT, k, 4 * k * MS)
    assert session.ipoc_step == 1 and "IPOC +1 per packet" in session.lock_text()
    steps = [session.advance(k, 4 * k * MS) for k in range(3, 50)]
    assert not any(s.gap for s in steps) and steps[-1].t == pytest.approx(0.004 * 48)
    assert session.cycle_alarm() == ""


def test_an_ipo_robot_against_an_ipo_fast_configuration_is_named():
    session = RobotSession()
    for k in range(3):
        session.offer(ROBOT, 12 * k, 12 * k * MS)
    assert "IPOC advances 12 ms per packet, the configured cycle is 4 ms" in (session.cycle_alarm())


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-50, 50, allow_nan=False), st.booleans()), min_size=1, max_size=60)
)
def test_a_limited_offset_is_one_step_from_whatever_the_robot_may_hold(commands):
    limiter = CorrectionLimiter(CorrectionLimits(total=20.0, step=1.0))
    held = {0}  # offsets (grid units) the robot may stand at: confirmed + unconfirmed since
    confirmed = 0
    last = 0
    for value, lost in commands:
        if lost:
            limiter.keep_unconfirmed()
            held |= {last}
        else:
            confirmed, held = last, {last}
        new = limiter.limit([value, 0, 0, 0, 0, 0]).steps[0]
        assert all(abs(new - h) <= 10_000 for h in held | {confirmed})
        last = new


def test_without_lost_replies_the_limiter_is_unchanged():
    limiter = CorrectionLimiter(CorrectionLimits(total=5.0, step=1.0))
    got = [limiter.limit([v, 0, 0, 0, 0, 0]).offset[0] for v in (3.0, 3.0, -3.0, -3.0)]
    assert got == [1.0, 2.0, 1.0, 0.0]
