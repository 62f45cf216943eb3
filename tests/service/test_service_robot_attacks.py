"""Issue 12's robot-side attacks against the running service, over real loopback sockets.

The robot (:mod:`robot_attacks`) is independent of teleweld's RSI code: it formats and
reads XML with the standard library, moves to start + RKorr only when the reply arrives
before its next packet, counts late replies in ``<Delay>``, and records where it stood
every cycle. The truths are the protocol's: the robot never moves more than the per-cycle
step (1 mm, serve's default) in any cycle, strangers get nothing, and the counts add up.
Counts, not timing: nothing here depends on how fast the machine is, except where a
measured rate decides which truth applies (said so at the assert).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import robot_attacks as ra

STEP = ra.STEP_MM + 1e-9


def test_a_2khz_stranger_gets_nothing_and_never_moves_the_robot():
    # 5 s: tracking a 0.6 s weave, presses at 2.6 s (the 2 s window is full) and 3.8 s (a
    # second chance if the machine's load made the first window unusable; or the hand-back)
    # The hand (a thread beside the 2 kHz stranger's) may be silent for 1 s before it counts
    # as lost: on a loaded machine its 50 Hz frames came 0.1 s apart and more, the cell
    # rightly restarted its history and refused both presses, and no handover was tested.
    # The watchdog is not the subject here (tests/service/test_service_cell.py has it).
    robot, (stranger,), summary = ra.attack(
        {"cycles": 1250},
        [(2000.0, {})],
        press_at=(2.6, 3.8),
        amplitude=20.0,
        period=0.6,
        link={"watchdog_timeout_s": 1.0},
        tables={"filter": {"max_dropout_s": 1.0}},
    )
    states = [e["message"] for e in summary.events if e["kind"] == "state"]
    assert "tracking → extrapolating" in states, summary.events  # through the handover
    assert stranger.sent > 100 and stranger.replies == 0
    assert robot.max_step() <= STEP
    # every datagram the kernel delivered is counted; a full receive buffer (the service
    # reading late on a loaded machine) drops some before the service sees them
    assert stranger.sent - robot.service_drops <= summary.robot["foreign_total"] <= stranger.sent
    assert robot.on_time > 0
    # every robot packet was answered or superseded by the robot's own newer one (or never
    # reached the service: dropped by the kernel at its full receive buffer)
    assert robot.replies + summary.superseded >= robot.cycles - 1 - robot.service_drops


def test_a_strangers_packet_before_the_robots_first_does_not_set_the_start_pose():
    robot, _, summary = ra.attack({"cycles": 250}, before_robot=[{"pose": (1e308,) * 6}])
    assert summary.start_pose is not None
    np.testing.assert_allclose(summary.start_pose, ra.START, atol=1e-9)
    assert robot.max_step() <= STEP


@pytest.mark.parametrize("kind", ["behind each packet", "1000 per second"])
def test_junk_never_drops_the_robots_reply(kind):
    if kind == "behind each packet":
        robot, _, summary = ra.attack({"cycles": 300, "junk_behind": True})
        junk = robot.cycles
    else:
        robot, (stranger,), summary = ra.attack({"cycles": 1250}, [(1000.0, {"junk": True})])
        junk = stranger.sent
    # before the lock (3 packets) junk is a would-be robot's packet: refused as malformed;
    # after it, foreign: counted, never parsed
    # every junk datagram the kernel delivered is counted (a full receive buffer, the
    # service reading late on a loaded machine, drops some before the service sees them)
    assert junk - robot.service_drops <= summary.robot["foreign_total"] + summary.malformed <= junk
    assert summary.malformed <= 3 or kind == "1000 per second"
    assert summary.malformed_reasons.keys() <= {"malformed"}
    assert robot.replies + summary.superseded >= robot.cycles - 1 - robot.service_drops
    assert robot.max_step() <= STEP


def test_a_robot_restart_starts_from_its_pose_with_zero_correction():
    robot, _, summary = ra.attack({"cycles": 500, "restart_at": 250})
    assert robot.first_restart_correction is not None
    assert np.abs(robot.first_restart_correction[:3]).max() <= STEP
    assert robot.max_step() <= STEP
    restarts = [a for a in summary.alarms if a["kind"] == "robot-restart"]
    # silent beyond its late limit, the robot lost its lock and locked again (a handshake)
    assert len(restarts) == 1 and "new robot session" in restarts[0]["message"]


def test_one_absurd_delay_does_not_latch_a_stop():
    # The robot's late limit is its 250 packets: in 250 cycles it can count at most 249
    # genuine late replies (a loaded machine answers many late, and at the default limit of
    # 100 the robot rightly stops), so a late-limit alarm here can only be the absurd one
    # (1e18) believed. The session timeout fits the limit (1.25 x 250 x 4 ms).
    _, _, summary = ra.attack(
        {"cycles": 250, "delay_at": 100},
        link={"max_late": 250},
        rsi={"session_timeout_s": 1.25},
    )
    assert "late-limit" not in ra.alarm_kinds(summary)
    assert summary.robot["delay_refused"] >= 1


def test_a_fast_sender_does_not_run_the_cell_fast():
    robot, _, summary = ra.attack({"cycles": 1100, "period": 0.00276}, amplitude=100.0)
    # the hand asks for 419 mm/s; the motion limit is 250 mm/s of the link's time, which
    # may run ahead of real time by 1 % plus two cycles (8 ms of the 0.25 s window: 3.2 %),
    # and the window may hold one 4 ms step more than its share (1.6 %): at most 5.8 %
    assert robot.speed() <= 250.0 * 1.058
    achieved = float(np.mean(np.diff(robot.sent_at)))
    if achieved < 0.0032:  # the machine did send faster than 4 ms: the cycle is named
        cycle = [a for a in summary.alarms if a["kind"] == "robot-cycle"]
        assert cycle and "configured cycle is 4 ms" in cycle[0]["message"]


def test_a_fast_sender_does_not_catch_up_lost_replies_fast():
    """40 replies in a row lost: the limiter holds the offset back while the command moves on
    (each unconfirmed step is kept within one step of every offset since the last
    confirmed). The backlog is paid off one step per cell cycle, not one per packet: a
    2.76 ms sender answered with a step on every packet moved 347 mm/s here."""
    robot, _, _ = ra.attack(
        {"cycles": 1100, "period": 0.00276, "drop_run": (400, 40)}, amplitude=100.0
    )
    assert robot.late >= 40
    assert robot.speed() <= 250.0 * 1.058  # the bound of the test above, for the same reasons


def test_after_lost_replies_the_robot_catches_up_within_the_motion_limits():
    """40 replies in a row lost during a weave, three times: the offset the robot holds
    falls behind the cell's command (13 mm at most here). What the robot then receives keeps serve's
    [limits]: per robot cycle, the second difference of the X Y Z offsets it applied is at
    most max_acceleration·T² (20 m/s² x (4 ms)² = 0.32 mm) and their step at most
    max_speed·T (1 mm), plus the grid's slack. Counted over cycles whose replies all came
    in time (a lost reply is the robot's own stop, and the first reply after a loss may be
    up to one step from where it stood: the unconfirmed rule, which wins). Before the ramp
    the limiter paid the backlog off at the full 1 mm per cycle and stopped dead on the
    command: a change of speed of some 0.8 mm per cycle²."""
    runs = ((300, 40), (550, 40), (800, 40))  # three: a late reply may hide one rejoin
    robot, _, summary = ra.attack({"cycles": 1100, "drop_runs": runs}, amplitude=20.0)
    assert robot.late >= 120
    positions = np.array(robot.positions)[:, :3] - ra.START[:3]
    applied = np.array(robot.applied)
    change = np.linalg.norm(np.diff(positions, 2, axis=0), axis=1)
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    in_time = applied[:-2] & applied[1:-1] & applied[2:]
    pairs = applied[:-1] & applied[1:]
    after = np.arange(len(change)) >= 340  # from the first reply after the first run
    assert (in_time & after).sum() >= 100, "too few replies in time to judge the catch-up"
    limits = ra.config().controller.limits
    cycle = 0.004
    slack = 5e-4  # 5 grid units of 0.1 µm: the ramp's documented rounding slack
    assert change[in_time].max() <= limits.max_acceleration_mm_s2 * cycle**2 + slack
    assert steps[pairs].max() <= limits.max_speed_mm_s * cycle + 3e-4
    assert "robot-restart" not in ra.alarm_kinds(summary)


def test_an_ipoc_counting_cycles_is_named_and_not_a_gap():
    robot, _, summary = ra.attack({"cycles": 250, "ipoc_step": 1})
    locked = [e for e in summary.events if e["kind"] == "robot"]
    assert len(locked) == 1 and "IPOC +1 per packet" in locked[0]["message"]
    assert "robot-cycle" not in ra.alarm_kinds(summary)
    assert summary.ipoc_gaps <= summary.superseded  # only packets skipped as superseded
    assert robot.max_step() <= STEP


def test_after_a_lost_reply_the_robot_never_takes_two_steps():
    robot, _, _ = ra.attack({"cycles": 500, "drop_every": 7})
    assert robot.late >= 500 // 7 - 1
    assert robot.max_step() <= STEP


@pytest.mark.parametrize("kind", ["pause_at", "glitch_at"])
def test_a_robot_that_did_not_restart_keeps_its_correction(kind):
    """A 0.3 s pause (under the robot's 0.4 s late limit) or one pose reported 30 mm off:
    the robot still holds its correction, so answering zero would be the jump."""
    robot, _, summary = ra.attack({"cycles": 750, kind: 400})
    assert robot.max_step() <= STEP
    assert "robot-restart" not in ra.alarm_kinds(summary)
    if kind == "glitch_at":
        assert "robot-pose" in ra.alarm_kinds(summary)


def test_an_absurd_finite_pose_is_a_bad_value_and_the_service_goes_on():
    """RIst X = 1e20 from the locked robot once: refused as bad-value, answered with a hold.

    (Once, or a few times while a loaded machine's service skips them as superseded: the
    robot repeats it until one is answered.) The service goes on: every packet is answered
    or superseded by a newer one, and the robot is still served on time."""
    robot, _, summary = ra.attack({"cycles": 500, "absurd_at": 250})
    assert 1 <= summary.malformed_reasons.get("bad-value", 0) <= robot.absurd_sent
    assert robot.replies + summary.superseded >= robot.cycles - 1 - robot.service_drops
    assert robot.on_time > 0 and robot.max_step() <= STEP


@pytest.mark.parametrize("counts", [False, True], ids=["stalled", "link-lost"])
def test_a_robot_silent_beyond_the_timeout_but_in_its_session_keeps_its_correction(counts):
    """0.7 s of silence (over serve's 0.5 s timeout) from a robot whose late limit is
    longer: its IPOC is the next one (a stall), or it ran on and counted every missed
    cycle in <Delay>; either way it holds its correction, and a zero would be the jump."""
    robot, _, summary = ra.attack(
        {"cycles": 900, "pause_at": 400, "pause_s": 0.7, "pause_counts": counts}
    )
    assert robot.max_step() <= STEP
    assert "robot-restart" not in ra.alarm_kinds(summary)
    assert summary.robot["resumed"] == 1 and summary.robot["sessions"] == 1


@pytest.mark.parametrize("restart_at", [None, 300])
def test_a_robot_still_in_an_earlier_session_is_not_commanded(restart_at):
    """A service (re)started under a robot holding -21.7 mm with 300 late replies counted
    gives it no zero: no reply until RSI starts again (IPOC 0, Delay 0), then a session."""
    held = (0.0, -21.7, 0.0, 0.0, 0.0, 0.0)
    robot, _, summary = ra.attack(
        {"cycles": 700, "held": held, "start_delay": 300, "restart_at": restart_at}
    )
    assert robot.max_step() <= STEP
    stale = [a for a in summary.alarms if a["kind"] == "robot-restart"]
    assert stale and "still in an earlier RSI session" in stale[0]["message"]
    assert summary.robot["unanswered_stale"] > 0
    if restart_at is None:
        assert robot.replies == 0  # never commanded
    else:  # the fresh RSI session is served: each of its packets answered or superseded
        fresh = robot.cycles - restart_at - 1
        answered = robot.replies + summary.superseded
        assert robot.on_time > 0 and answered >= fresh - 1 - robot.service_drops


def test_one_lower_delay_does_not_freeze_tracking():
    """One <Delay D="0"> from a robot that has counted 5 late replies: the genuine count
    goes on being believed, so the robot follows the hand as in the same run without it."""

    def travel(robot):
        """Mean y travel (mm) per reply applied from cycle 450 on: the robot moves only
        when a reply comes in time, and a loaded machine's late replies differ by run."""
        y = np.array(robot.positions)[450:, 1]
        return float(np.abs(np.diff(y)).sum()) / max(1, sum(robot.applied[451:]))

    kw = {"cycles": 800, "start_delay": 5}
    # a late limit (1000) the robot's genuine count (5 + at most 799) cannot reach: at the
    # default 100 a loaded machine's late replies stop the robot, and its count is no longer
    # followed (the session timeout fits the limit: 1.25 x 1000 x 4 ms)
    limit = {"link": {"max_late": 1000}, "rsi": {"session_timeout_s": 5.0}}
    control, _, _ = ra.attack(kw, **limit)
    robot, _, summary = ra.attack({**kw, "delay_at": 300, "delay_value": "0"}, **limit)
    assert summary.robot["delay_refused"] <= 1
    # frozen, it followed under 1 % of the hand (5 of 637 mm in 350 cycles: 0.014 mm per
    # reply); per applied reply two runs differ by the hand's phase, never by half
    assert travel(robot) >= 0.5 * travel(control) > 0.15, (travel(robot), travel(control))
    assert robot.max_step() <= STEP
