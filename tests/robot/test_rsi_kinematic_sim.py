"""``robot-sim`` with joints: RKorr through the IK, real AIPos, and a robot-like stop."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli._app import app
from teleweld.recording import read_recording
from teleweld.robot import (
    DEFAULT_KINEMATIC_START_POSE,
    CorrectionLimits,
    RobotKinematics,
    RobotSimulator,
    RsiReferencePeer,
)

runner = CliRunner()


def test_cartesian_corrections_drive_the_joints():
    def command(packet):
        k = packet.ipoc // 4
        return (0.0, 0.5 * k, -0.2 * k, 0.0, 0.0, 0.0)

    with RsiReferencePeer(command, limits=CorrectionLimits(total=300.0, step=1.0)) as peer:
        peer.start(idle_timeout=3.0)
        sim = RobotSimulator(
            port=peer.address[1], duration=0.2, correction_limit=300.0, kinematics=RobotKinematics()
        )
        result = sim.run()
    assert result.stop_reason == "duration" and result.cycles == 50
    start = np.array(DEFAULT_KINEMATIC_START_POSE)
    for packet in peer.packets:
        # RIst moves by the applied correction; the flange points down, so A1 = -atan2(y, x)
        # of the TCP and A2 + A3 + A5 = 90 deg keeps it pointing down.
        x, y = packet.rist[0], packet.rist[1]
        assert packet.aipos[0] == pytest.approx(-math.degrees(math.atan2(y, x)), abs=2e-4)
        assert sum(packet.aipos[i] for i in (1, 2, 4)) == pytest.approx(90.0, abs=1e-3)
        assert packet.rist[2] - start[2] == pytest.approx(
            -0.4 * (packet.rist[1] - start[1]), abs=5e-4
        )
    assert result.poses[-1][1] - start[1] > 0
    np.testing.assert_allclose(result.joints[-1], peer.packets[-1].aipos, atol=1e-4)


def test_robot_stops_at_the_software_limit_switch_with_the_controllers_message():
    # Turn the tool about Z (A) by 0.2 deg per cycle, starting with A6 10 deg short of its
    # +350 deg limit switch: A6 takes most of that turn and runs into the switch.
    kin = RobotKinematics()
    start_joints = (0.0, -80.0, 100.0, 0.0, 60.0, 340.0)
    with RsiReferencePeer(
        lambda p: (0, 0, 0, 0.2 * (p.ipoc // 4), 0, 0), limits=CorrectionLimits(300.0)
    ) as peer:
        peer.start(idle_timeout=3.0)
        sim = RobotSimulator(
            port=peer.address[1],
            duration=1.0,
            correction_limit=(300, 300, 300, 15, 15, 15),
            kinematics=kin,
            start_joints=start_joints,
        )
        result = sim.run()
    assert result.stop_reason == "joint-limit", result.message
    assert "Software limit switch +A6" in result.message
    assert 345.0 < result.joints[-1][5] <= 350.0
    assert result.cycles < 250


def test_cli_writes_joint_and_cartesian_columns_and_stops_with_exit_1(tmp_path):
    out = tmp_path / "executed.csv"
    # 1 mm per cycle outwards (250 mm/s): the arm runs out of reach and the robot stops.
    with RsiReferencePeer(
        lambda p: (1.0 * (p.ipoc // 4), 0, 0, 0, 0, 0), limits=CorrectionLimits(800.0)
    ) as peer:
        peer.start(idle_timeout=3.0)
        result = runner.invoke(
            app,
            [
                "robot-sim",
                "--port",
                str(peer.address[1]),
                "-d",
                "3",
                "--correction-limit",
                "800",
                "-o",
                str(out),
            ],
        )
    assert result.exit_code == 1, result.output
    assert "robot stopped after" in result.output
    recording = read_recording(out)
    header = next(line for line in out.read_text().splitlines() if not line.startswith("#"))
    assert header.split(",") == [
        *"t,x,y,z,a,b,c".split(","),
        *[f"A{i}" for i in range(1, 7)],
        "ipoc",
        "delay",
    ]
    assert len(recording.t) < 750
    kin = RobotKinematics()
    last = [recording.extra[f"A{i}"][-1] for i in range(1, 7)]
    np.testing.assert_allclose(kin.forward(last)[:3], recording.poses[-1][:3], atol=1e-3)


def test_cli_default_correction_limit_matches_serve():
    result = runner.invoke(app, ["robot-sim", "--help"])
    assert "300,300,300,15,15,15" in result.output.replace(" ", "")
