"""KR 6 R900 sixx kinematics against closed-form poses from the published dimensions."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teleweld.robot import (
    KR6_R900_HOME,
    IkStatus,
    RobotKinematics,
    kuka_pose_from_matrix,
    matrix_from_kuka_pose,
)

# The manufacturer's dimensions (mm), written out here as the test's own truth.
H1, A2, L2, A3, L3, L4 = 400.0, 25.0, 455.0, 35.0, 420.0, 80.0
DOWN = np.diag([-1.0, 1.0, -1.0])  # flange z pointing down, x towards -X
RY90 = Rotation.from_euler("y", 90, degrees=True).as_matrix()


@pytest.fixture(scope="module")
def robot():
    return RobotKinematics()


def test_home_flange_pose(robot):
    m = robot.forward_matrix(KR6_R900_HOME)
    # Upper arm vertical, forearm horizontal, flange pointing down.
    np.testing.assert_allclose(m[:3, 3], [A2 + L3, 0.0, H1 + L2 + A3 - L4], atol=1e-9)
    np.testing.assert_allclose(m[:3, :3], DOWN, atol=1e-12)
    np.testing.assert_allclose(robot.forward(KR6_R900_HOME), [445, 0, 810, 180, 0, 180], atol=1e-9)


def test_all_zero_is_the_arm_stretched_forward(robot):
    m = robot.forward_matrix([0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(m[:3, 3], [A2 + L2 + L3 + L4, 0.0, H1 + A3], atol=1e-9)
    np.testing.assert_allclose(m[:3, :3], RY90, atol=1e-12)  # flange z along +X


def test_a1_turns_about_the_negative_z_axis(robot):
    # KUKA's A1 positive turns clockwise seen from above: +90 deg moves the arm to -Y.
    m = robot.forward_matrix([90, -90, 90, 0, 90, 0])
    np.testing.assert_allclose(m[:3, 3], [0.0, -(A2 + L3), H1 + L2 + A3 - L4], atol=1e-9)


def test_wrist_singular_pose_and_zero_manipulability(robot):
    joints = [0, -90, 90, 0, 0, 0]  # A5 = 0: A4 and A6 in line
    m = robot.forward_matrix(joints)
    np.testing.assert_allclose(m[:3, 3], [A2 + L3 + L4, 0.0, H1 + L2 + A3], atol=1e-9)
    jac = robot.jacobian(joints)
    np.testing.assert_allclose(jac[3:, 3], jac[3:, 5], atol=1e-12)  # parallel axes
    assert robot.manipulability(joints) < 1e-12
    assert robot.manipulability(KR6_R900_HOME) > 1e-3


def test_published_reach_of_901_5_mm(robot):
    # Arm stretched horizontally: A2 = 0 and the forearm (420 along, 35 up) turned level.
    stretch = math.degrees(math.atan2(A3, L3))
    wrist = robot.wrist_point([0, 0, stretch, 0, 90, 0])
    assert wrist[2] == pytest.approx(H1, abs=1e-9)
    assert math.hypot(wrist[0], wrist[1]) == pytest.approx(901.5, abs=0.05)
    assert robot.arm_length() + A2 == pytest.approx(901.5, abs=0.05)


def test_tool_frame_moves_the_tcp_along_the_flange_axis():
    torch = RobotKinematics(tool=(0, 0, 100, 0, 0, 0))
    np.testing.assert_allclose(torch.forward(KR6_R900_HOME)[:3], [445, 0, 710], atol=1e-9)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_ik_round_trip_from_a_nearby_seed(robot, seed):
    rng = np.random.default_rng(seed)
    q = np.array([20, -70, 100, 30, 60, -40]) + rng.uniform(-15, 15, 6)
    pose = robot.forward(q)
    solution = robot.inverse(pose, q + rng.uniform(-5, 5, 6))
    assert solution.status is IkStatus.OK, solution.message
    np.testing.assert_allclose(solution.joints, q, atol=1e-5)
    np.testing.assert_allclose(robot.forward(solution.joints)[:3], pose[:3], atol=1e-4)


def test_ik_of_the_home_pose_finds_home(robot):
    solution = robot.inverse([445, 0, 810, 180, 0, 180], [5, -85, 85, 5, 85, 5])
    assert solution.ok
    np.testing.assert_allclose(solution.joints, KR6_R900_HOME, atol=1e-5)


def test_unreachable_pose_is_a_workspace_error(robot):
    solution = robot.inverse([1200, 0, 700, 180, 0, 180])
    assert solution.status is IkStatus.WORKSPACE
    assert "Workspace exceeded" in solution.message
    assert "876.5 mm" in solution.message  # 455 + sqrt(420^2 + 35^2)


def test_joint_beyond_its_limit_is_a_software_limit_switch(robot):
    q = np.array([0, -80, 100, 0, 125, 0])  # A5 beyond +120
    solution = robot.inverse(robot.forward(q), q + 1.0)
    assert solution.status is IkStatus.JOINT_LIMIT
    assert solution.message.startswith("Software limit switch +A5")


def test_wrist_singular_target_is_refused(robot):
    q = np.array([0, -80, 100, 10, 0.5, 0])
    solution = robot.inverse(robot.forward(q), q + np.array([0, 0, 0, 0, 1.0, 0]))
    assert solution.status is IkStatus.SINGULAR
    assert "Wrist axis singularity" in solution.message


def test_elbow_singularity_when_stretched(robot):
    stretch = math.degrees(math.atan2(A3, L3))
    assert "Elbow" in robot.singularity([0, -30, stretch + 0.5, 0, 60, 0])
    assert robot.singularity([0, -30, stretch + 10, 0, 60, 0]) == ""


def test_joint_limit_margin(robot):
    np.testing.assert_allclose(
        robot.joint_limit_margin(KR6_R900_HOME), [170, 100, 66, 185, 30, 350]
    )


def test_kuka_abc_round_trip_and_gimbal_lock():
    pose = [10, 20, 30, 40, -50, 60]
    np.testing.assert_allclose(kuka_pose_from_matrix(matrix_from_kuka_pose(pose)), pose)
    m = matrix_from_kuka_pose([0, 0, 0, 30, 90, 0])
    back = matrix_from_kuka_pose(kuka_pose_from_matrix(m))
    np.testing.assert_allclose(back, m, atol=1e-12)
    with pytest.raises(ValueError, match="6 finite"):
        matrix_from_kuka_pose([0, 0, 0, math.nan, 0, 0])
