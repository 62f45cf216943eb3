"""The robot executing corrections on joints: moves, and stops as a controller stops."""

import math

import numpy as np
import pytest

from teleweld.robot import (
    DEFAULT_KINEMATIC_START_POSE,
    KinematicDrive,
    RobotKinematics,
)


@pytest.fixture(scope="module")
def kin():
    return RobotKinematics()


def test_start_pose_and_a_cartesian_move(kin):
    drive = KinematicDrive(kin)
    np.testing.assert_allclose(
        drive.start_pose, DEFAULT_KINEMATIC_START_POSE, atol=1e-3
    )  # IK tolerance 1e-4 mm
    assert drive.move([0, 2.0, -1.0, 0, 0, 0]) is None
    np.testing.assert_allclose(
        drive.pose, np.add(DEFAULT_KINEMATIC_START_POSE, [0, 2, -1, 0, 0, 0]), atol=1e-4
    )
    # Flange pointing down: the wrist is straight above the TCP, so A1 = -atan2(y, x).
    assert drive.joints[0] == pytest.approx(-math.degrees(math.atan2(2.0, 500.0)), abs=1e-6)


def test_a_jump_beyond_the_joint_speed_stops_the_robot(kin):
    drive = KinematicDrive(kin)
    stop = drive.move([0, 50.0, 0, 0, 0, 0])  # 50 mm sideways in one 4 ms cycle
    assert stop is not None and stop.reason == "speed"
    needed = math.degrees(math.atan2(50.0, 500.0)) / 0.004  # A1 turn per cycle
    assert stop.message.startswith("Velocity limit A1")
    assert f"{needed:.0f} deg/s" in stop.message and "360 deg/s" in stop.message
    np.testing.assert_allclose(drive.pose, drive.start_pose)  # did not move


def test_out_of_reach_stops_with_workspace(kin):
    drive = KinematicDrive(kin)
    stop = None
    for k in range(1, 3000):
        stop = drive.move([0.5 * k, 0, 0, 0, 0, 0])  # 125 mm/s outwards
        if stop:
            break
    # Near the stretched arm the joints would have to turn ever faster, or the arm is singular
    # or out of reach: any of these stops it, before the wrist leaves the reach.
    assert stop is not None and stop.reason in ("workspace", "singular", "speed")
    # The arm cannot reach further than 876.5 mm from A2 (455 + sqrt(420^2 + 35^2)).
    wrist = kin.wrist_point(drive.joints)
    assert kin.arm_extension(wrist) <= 876.5


def test_joint_correction_to_a_software_limit_switch(kin):
    drive = KinematicDrive(kin, kind="joint", start_joints=(0, -80, 100, 0, 60, 0))
    for k in range(1, 100):
        stop = drive.move([0, 0, 0, 0, 1.0 * k, 0])
        if stop:
            break
    # A5 may reach +120 deg (60 + 60) but not 121.
    assert k == 61 and stop.reason == "joint-limit"
    assert stop.message == "Software limit switch +A5 (121.0 deg > 120 deg)"
    assert drive.joints[4] == pytest.approx(120.0)


def test_approaching_the_wrist_singularity_stops(kin):
    drive = KinematicDrive(kin, start_joints=(0, -90, 110, 0, 10, 0))
    for k in range(1, 2000):
        stop = drive.move([0, 0, -0.2 * k, 0, 0, 0])  # straight down: A5 runs to 0
        if stop:
            break
    assert stop is not None and stop.reason == "singular"
    assert "Wrist axis singularity" in stop.message
    assert 2.0 <= drive.joints[4] < 2.5  # stopped before the 2 deg margin


def test_unreachable_start_is_refused(kin):
    with pytest.raises(ValueError, match="Workspace exceeded"):
        KinematicDrive(kin, start_pose=(1500, 0, 400, 180, 0, 180))
    with pytest.raises(ValueError, match="Wrist axis singularity"):
        KinematicDrive(kin, start_joints=(0, -90, 90, 0, 0, 0))
