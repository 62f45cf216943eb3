"""The offline ``teleweld session``'s reach report: the tool's tip, from the robot's start.

Truth, by hand from KUKA's published dimensions: the TCP of a straight torch of L mm along
the flange's z, pointing down at X = 445 mm, Y = 0, has its wrist point L + 80 mm straight
above it, 420 mm in front of A2 (A2 at X = 25, Z = 400). Pointing down means
A5 = 90 deg + the forearm's elevation φ, so A5's +120 deg limit switch is reached at
φ = 30 deg. There the forearm (420 mm along, 35 mm across) spans (420 cos φ - 35 sin φ,
420 sin φ + 35 cos φ), the upper arm (455 mm) makes up the rest of the 420 mm in X, and the
wrist's height follows; the TCP's boundary is that height less L + 80 mm, so a torch of
L mm moves the boundary down by exactly L.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.recording import write_recording
from teleweld.session import ROBOT_START_POSE, robot_path

runner = CliRunner()
CLIMB_MM_S = 10.0  # the hand climbs straight up
SAMPLE_MM = CLIMB_MM_S * 0.004 * 5  # the reach report drives every 5th cycle: 0.2 mm apart


def boundary_z(tool_mm: float) -> float:
    """Where the climbing TCP reaches A5 = +120 deg (mm), worked out by hand."""
    phi = math.radians(30.0)
    forearm_x = 420 * math.cos(phi) - 35 * math.sin(phi)
    forearm_z = 420 * math.sin(phi) + 35 * math.cos(phi)
    upper_cos = (445.0 - 25.0 - forearm_x) / 455.0
    wrist_z = 400.0 + 455.0 * math.sqrt(1 - upper_cos**2) + forearm_z
    return wrist_z - 80.0 - tool_mm


@pytest.fixture(scope="module")
def climb(tmp_path_factory):
    folder = tmp_path_factory.mktemp("climb")
    t = np.arange(0.0, 16.0 + 1e-9, 0.02)  # 50 Hz, 160 mm up, orientation constant
    poses = np.zeros((t.size, 6))
    poses[:, 2] = CLIMB_MM_S * t
    write_recording(folder / "climb.csv", t, poses)
    return folder


def session_reach(folder, *options):
    run = runner.invoke(
        app,
        [
            "session",
            "--input",
            str(folder / "climb.csv"),
            "--press",
            "16",
            "-o",
            str(folder / "s.csv"),
            "--json",
            *options,
        ],
    )
    assert run.exit_code == 0, run.output
    return json.loads(run.output.strip().splitlines()[-1])["reach"]


def config(folder, tool_mm: float):
    path = folder / f"cell-{tool_mm:g}.toml"
    path.write_text(
        f"[rsi]\nstart_pose = [445.0, 0.0, 880.0, 180.0, 0.0, 180.0]\n[robot.tool]\nz = {tool_mm}\n"
    )
    return path


@pytest.mark.parametrize("tool_mm", [0.0, 100.0])
def test_a_straight_torch_moves_the_reach_boundary_down_by_its_length(climb, tool_mm):
    reach = session_reach(climb, "--config", str(config(climb, tool_mm)))
    assert reach["tool"] == [0.0, 0.0, tool_mm, 0.0, 0.0, 0.0]
    assert reach["robot_start"] == [445.0, 0.0, 880.0, 180.0, 0.0, 180.0]
    assert reach["reachable"] is False and reach["stop_reason"] == "joint-limit"
    assert "+A5" in reach["stop_message"]
    x, y, z = reach["stop_pose"][:3]
    assert (x, y) == pytest.approx((445.0, 0.0), abs=1e-6)
    # the first driven sample beyond the boundary: at most one sample past it
    assert boundary_z(tool_mm) <= z <= boundary_z(tool_mm) + SAMPLE_MM + 1e-6
    assert boundary_z(0.0) - boundary_z(100.0) == pytest.approx(100.0)


def test_the_tool_option_is_the_same_as_the_configs(climb):
    start = config(climb, 0.0)  # the start pose from the config, the tool from --tool?
    run = runner.invoke(
        app,
        ["session", "--input", str(climb / "climb.csv"), "--press", "16", "-o",
         str(climb / "s.csv"), "--config", str(start), "--tool", "0,0,100,0,0,0"],
    )  # fmt: skip
    assert run.exit_code == 2
    assert "give the tool frame by --tool or by --config's [robot.tool], not both" in run.output
    # --tool alone starts from the demo robot's pose (445, 0, 700): 160 mm up stays short
    # of the 100 mm torch's boundary (909.3 mm) by 49 mm
    reach = session_reach(climb, "--tool", "0,0,100,0,0,0")
    assert reach["robot_start"] == list(ROBOT_START_POSE)
    assert reach["tool"] == [0.0, 0.0, 100.0, 0.0, 0.0, 0.0]
    assert reach["reachable"] is True
    # a 300 mm torch: its boundary is 709.3 mm, so it stops 9.3 mm into the climb
    reach = session_reach(climb, "--tool", "0,0,300,0,0,0")
    assert reach["reachable"] is False
    assert boundary_z(300.0) <= reach["stop_pose"][2] <= boundary_z(300.0) + SAMPLE_MM + 1e-6


def test_a_bad_config_fails_with_one_line_before_the_session(climb):
    bad = climb / "bad.toml"
    bad.write_text("[robot.tool]\nz = 'long'\n")
    run = runner.invoke(
        app,
        ["session", "--input", str(climb / "climb.csv"), "--press", "16", "-o",
         str(climb / "never.csv"), "--config", str(bad)],
    )  # fmt: skip
    assert run.exit_code == 2 and "tool" in run.output
    assert not (climb / "never.csv").exists()


def test_robot_path_is_the_robots_start_plus_the_correction():
    command = np.array([[10.0, 20.0, 30.0, 1.0, 2.0, 3.0], [11.0, 18.0, 35.0, 1.5, 2.0, 2.0]])
    path = robot_path(command, command[0], (445.0, 0.0, 700.0, 180.0, 0.0, 180.0))
    np.testing.assert_allclose(path[0], [445, 0, 700, 180, 0, 180])
    np.testing.assert_allclose(path[1], [446, -2, 705, 180.5, 0, 179])
