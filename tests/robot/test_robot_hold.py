"""The demo's robot: joints driven through the IK, holding (never jumping) where it cannot go.

Truths: an independent forward kinematics from the published dimensions (``tests/_kr6.py``,
scipy's rotations), the published axis speeds and limit switches, and the arm's reach
(455 + sqrt(420² + 35²) mm from A2), against which each commanded pose is classified before
the run: reachable, a step faster than A1 turns (360 deg/s), or out of reach.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _kr6 import angle_between, tcp_pose
from teleweld.robot import (
    DEFAULT_KINEMATIC_START_POSE,
    CorrectionLimits,
    RobotKinematics,
    RobotSimulator,
    RsiReferencePeer,
    joint_motion,
)

START = np.array(DEFAULT_KINEMATIC_START_POSE)  # 500, 0, 600 mm, pointing down
LOWER = np.array([-170.0, -190.0, -120.0, -185.0, -120.0, -350.0])  # published ranges
UPPER = np.array([170.0, 45.0, 156.0, 185.0, 120.0, 350.0])
SPEED = np.array([360.0, 300.0, 360.0, 381.0, 388.0, 615.0])  # deg/s
CYCLE = 0.004


def run_peer(command, cycles, **options):
    """The kinematic simulator, holding, against a peer answering ``command(k)``."""
    limits = CorrectionLimits(total=800.0, step=600.0)  # the peer sends the jumps as asked
    with RsiReferencePeer(lambda p: command(p.ipoc // 4), limits=limits) as peer:
        peer.start(idle_timeout=3.0)
        sim = RobotSimulator(
            port=peer.address[1],
            duration=cycles * CYCLE,
            correction_limit=800.0,
            kinematics=RobotKinematics(),
            max_late=cycles,  # a slow machine's late replies do not end the run
            **options,
        )
        return sim.run(), peer.packets


def test_joint_motion_of_a_hand_built_path():
    # A1 turns 0.36 deg per 4 ms cycle (90 deg/s, 25 % of 360); A5 climbs 0.5 deg per cycle
    # (125 deg/s, 32.2 % of 388) from 100 to 117.5 deg: 2.5 deg short of its +120 deg switch.
    k = np.arange(36)[:, None]
    joints = np.hstack([0.36 * k, -90 + 0 * k, 90 + 0 * k, 0 * k, 100 + 0.5 * k, 0 * k])
    motion = joint_motion(RobotKinematics(), joints, CYCLE)
    assert motion.min_limit_margin_deg == pytest.approx(2.5)
    assert (motion.min_limit_margin_axis, motion.min_limit_margin_index) == ("A5", 35)
    np.testing.assert_allclose(motion.peak_speed_deg_s, [90, 0, 0, 0, 125, 0], atol=1e-9)
    assert motion.peak_speed_share == pytest.approx(125 / 388)
    assert motion.peak_speed_axis == "A5"
    np.testing.assert_allclose(motion.speed_limit_deg_s, SPEED)


def test_held_where_the_command_is_too_fast_or_out_of_reach_and_never_moved():
    # 0-39 zero; 40-79 a 30 mm jump sideways (A1 would turn atan(30/500) = 3.43 deg in one
    # cycle, 859 deg/s); 80-119 500 mm outwards (the wrist 1000 - 25 mm from A1's axis at a
    # height 280 mm above A2: hypot(975, 280) = 1014 mm > 876.5 mm of arm); 120-159 zero.
    def command(k):
        if 40 <= k < 80:
            return (0.0, 30.0, 0.0, 0.0, 0.0, 0.0)
        if 80 <= k < 120:
            return (500.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        return (0.0,) * 6

    assert math.degrees(math.atan2(30.0, 500.0)) / CYCLE > SPEED[0]
    assert math.hypot(1000.0 - 25.0, 600.0 + 80.0 - 400.0) > 455 + math.hypot(420, 35)
    result, packets = run_peer(command, 160, on_fault="hold")
    assert result.stop_reason == "duration" and result.cycles == 160  # held, not stopped
    offset = result.targets - START  # what each packet's robot was asked to be at
    sideways = np.isclose(offset[:, 1], 30.0)
    outwards = np.isclose(offset[:, 0], 500.0)
    assert sideways.any() and outwards.any()  # both phases reached the robot
    np.testing.assert_array_equal(result.held, sideways | outwards)
    assert result.held_reasons == {
        "speed": int(sideways.sum()),
        "workspace": int(outwards.sum()),  # the IK did not converge
    }
    assert "Velocity limit A1" in result.first_hold
    # the robot never moved: every packet reported the start pose and the start joints
    np.testing.assert_allclose(result.poses, np.tile(result.poses[0], (160, 1)), atol=1e-12)
    np.testing.assert_allclose(result.poses[0], START, atol=1e-3)  # IK tolerance 1e-4 mm
    for packet in packets:
        np.testing.assert_allclose(packet.aipos, result.joints[0], atol=1e-4)
    assert result.step_ns.shape == (160,) and np.all(result.step_ns > 0)


def test_a_held_robot_moves_on_without_a_jump_once_the_command_is_near_again():
    # A 50 mm/s ramp in y with a 5-cycle blip 30 mm further at cycles 40-44: held there,
    # then the ramp (1 mm on from the held pose) is within a cycle's A1 speed again.
    def command(k):
        return (0.0, 0.2 * k + (30.0 if 40 <= k < 45 else 0.0), 0.0, 0.0, 0.0, 0.0)

    result, packets = run_peer(command, 120, on_fault="hold")
    assert result.stop_reason == "duration"
    blip = (result.targets[:, 1] - START[1]) > 0.2 * np.arange(120) + 10.0
    assert 0 < blip.sum() <= 5 + 2  # the blip's packets (a late reply may stretch it)
    np.testing.assert_array_equal(result.held, blip)
    # no jump: no joint ever turned faster than its rated speed
    steps = np.abs(np.diff(result.joints, axis=0)) / CYCLE
    assert np.all(steps <= SPEED + 1e-9)
    # outside the blip the robot is where it was asked, and its pose is the FK of its joints
    reached = ~result.held
    np.testing.assert_allclose(result.poses[reached], result.targets[reached], atol=1e-3)
    for pose, joints in zip(result.poses, result.joints, strict=True):
        oracle = tcp_pose(joints)
        np.testing.assert_allclose(pose[:3], oracle[:3], atol=1e-6)
        assert angle_between(pose[3:], oracle[3:]) < 1e-6
    # after the blip it moved on: the last packets follow the ramp
    assert result.poses[-1][1] - START[1] == pytest.approx(0.2 * 118, abs=0.5)
    assert len(packets) == 120


def test_robot_sim_still_stops_at_such_a_pose():
    result, _ = run_peer(lambda k: (0.0, 30.0 if k >= 10 else 0.0, 0, 0, 0, 0), 60)
    assert result.stop_reason == "speed" and "Velocity limit A1" in result.message
    assert result.cycles < 60 and not result.held.any()


def test_the_oracle_is_the_published_closed_form():
    # home: upper arm up, forearm level, flange down at (25 + 420, 0, 400 + 455 + 35 - 80)
    np.testing.assert_allclose(tcp_pose([0, -90, 90, 0, 90, 0])[:3], [445, 0, 810], atol=1e-9)
    assert angle_between(tcp_pose([0, -90, 90, 0, 90, 0])[3:], [180, 0, 180]) < 1e-9
    # all zero: stretched forward, flange z along +X, at 25 + 455 + 420 + 80 = 980, 400 + 35
    np.testing.assert_allclose(tcp_pose([0] * 6)[:3], [980, 0, 435], atol=1e-9)
    # and the model agrees with it on a few arbitrary joint sets
    kin = RobotKinematics(tool=(10, -20, 150, 30, 15, -5))
    rng = np.random.default_rng(3)
    for joints in rng.uniform(LOWER, UPPER, size=(20, 6)):
        pose, oracle = kin.forward(joints), tcp_pose(joints, (10, -20, 150, 30, 15, -5))
        np.testing.assert_allclose(pose[:3], oracle[:3], atol=1e-8)
        assert angle_between(pose[3:], oracle[3:]) < 1e-9
