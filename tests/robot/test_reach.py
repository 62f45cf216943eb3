"""Reach reports of commanded paths on the KR 6 R900 sixx."""

import math

import numpy as np
import pytest

from teleweld.robot import (
    DEFAULT_KINEMATIC_START_POSE,
    RobotKinematics,
    joint_path_margins,
    path_reach,
)


@pytest.fixture(scope="module")
def kin():
    return RobotKinematics()


def test_a_weave_in_front_of_the_robot_is_reachable(kin):
    t = np.arange(0, 2.0, 0.004)
    path = np.tile(DEFAULT_KINEMATIC_START_POSE, (len(t), 1))
    path[:, 1] += 20.0 * np.sin(2 * np.pi * t)  # 20 mm weave at 1 Hz
    path[:, 2] += 10.0 * t  # 10 mm/s travel
    reach = path_reach(kin, path)
    assert reach.reachable and reach.samples == len(t) and reach.stop_message == ""
    assert reach.margins.min_manipulability > 0.01
    np.testing.assert_allclose(kin.forward(reach.joints[-1])[:3], path[-1, :3], atol=1e-3)


def test_a_path_out_of_reach_stops_and_says_where(kin):
    t = np.arange(0, 4.0, 0.004)
    path = np.tile(DEFAULT_KINEMATIC_START_POSE, (len(t), 1))
    path[:, 0] += 150.0 * t  # 150 mm/s straight out: beyond 876.5 mm from A2 within 4 s
    reach = path_reach(kin, path)
    assert not reach.reachable and reach.stop_reason in ("workspace", "singular", "speed")
    assert 0 < reach.samples < len(t)
    # It stopped while the wrist was still within the arm's length of A2.
    assert kin.arm_extension(kin.wrist_point(reach.joints[-1])) <= 876.5


def test_margins_at_closed_form_configurations(kin):
    stretch = math.degrees(math.atan2(35.0, 420.0))
    joints = np.array([[0, -90, 90, 0, 90, 0], [0, -90, 90, 0, 0, 0], [0, -60, stretch, 0, 60, 0]])
    margins = joint_path_margins(kin, joints)
    assert margins.min_manipulability < 1e-12  # A5 = 0 in the second sample
    assert margins.min_manipulability_index == 1
    # Sample 2: A3 = 4.76 deg is 124.76 deg from -120; sample 1: A5 = 0 is 120 from each;
    # home's A5 = 90 is 30 deg from +120 -- the smallest.
    assert margins.min_limit_margin_deg == pytest.approx(30.0)
    assert (margins.min_limit_margin_axis, margins.min_limit_margin_index) == ("A5", 0)
