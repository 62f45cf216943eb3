"""``teleweld demo``'s robot simulator drives the KR 6 R900 sixx's joints (``--robot joints``).

Truths: an independent forward kinematics from KUKA's published dimensions
(``tests/_kr6.py``, scipy's rotations) for every pose the simulated robot reported, the
service's own session log for the commanded path, and the published limit switches and
axis speeds for what the report says the joints did.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from typer.testing import CliRunner

import teleweld.cli  # noqa: F401 - registers the commands
from _kr6 import angle_between, tcp_pose
from _webcam import demo_command, run_headless
from teleweld.cli import _demo
from teleweld.cli._app import app
from teleweld.recording import read_recording

pytestmark = pytest.mark.slow

LOWER = np.array([-170.0, -190.0, -120.0, -185.0, -120.0, -350.0])
UPPER = np.array([170.0, 45.0, 156.0, 185.0, 120.0, 350.0])
SPEED = np.array([360.0, 300.0, 360.0, 381.0, 388.0, 615.0])
CSV_MM = 1e-5  # the CSV files' six decimals, carried through the arm (deg -> mm)
IK_MM, IK_DEG = 1e-3, 1e-3  # the IK's acceptance (10 x its 1e-4 tolerance)


def _commanded_in_order(executed: np.ndarray, command: np.ndarray) -> np.ndarray:
    """For each reported pose, the first commanded pose it is (index), searched onwards."""
    matched, j = np.full(len(executed), -1), 0
    for k, pose in enumerate(executed):
        for i in range(j, min(j + 60, len(command))):
            if (
                np.linalg.norm(pose[:3] - command[i, :3]) <= IK_MM + CSV_MM
                and angle_between(pose[3:], command[i, 3:]) <= IK_DEG + CSV_MM
            ):
                matched[k], j = i, i
                break
    return matched


def test_the_demos_robot_reports_the_pose_its_joints_reach_along_the_commanded_path(tmp_path):
    run = run_headless(demo_command(), tmp_path / "demo", 6.0, 180)
    assert run.returncode == 0, run.stderr
    out = tmp_path / "demo" / "latest"
    summary = json.loads((out / "summary.json").read_text())
    executed = read_recording(out / "executed.csv")
    session = read_recording(out / "session.csv")
    joints = np.column_stack([executed.extra[f"A{i}"] for i in range(1, 7)])
    # every pose the robot reported is the forward kinematics of the joints it reported
    for pose, angles in zip(executed.poses, joints, strict=True):
        oracle = tcp_pose(angles)
        assert np.linalg.norm(pose[:3] - oracle[:3]) <= 10 * CSV_MM
        assert angle_between(pose[3:], oracle[3:]) <= 10 * CSV_MM
    # ... and a pose the service commanded, in the commanded order (a late reply repeats
    # one; a hold would leave the path, and none is expected on this weave)
    matched = _commanded_in_order(executed.poses, session.poses)
    assert np.mean(matched >= 0) >= 0.99, np.flatnonzero(matched < 0)[:10]
    found = matched[matched >= 0]
    assert np.all(np.diff(found) >= 0) and found[-1] >= len(session.t) - 60
    assert not executed.extra["held"].any()
    # the report's account of the joints, from the published limits and speeds
    report = summary["executed"]
    assert report["kinematic"] is True and report["cycles"] == executed.t.size
    margins = np.minimum(joints - LOWER, UPPER - joints)
    assert report["min_limit_margin_deg"] == pytest.approx(margins.min(), abs=1e-5)
    assert report["min_limit_margin_axis"] == f"A{np.argmin(margins.min(axis=0)) + 1}"
    peak = np.abs(np.diff(joints, axis=0)).max(axis=0) / 0.004
    np.testing.assert_allclose(report["peak_joint_speed_deg_s"], peak, atol=1e-3)
    assert report["peak_speed_share"] == pytest.approx((peak / SPEED).max(), abs=1e-5)
    assert report["held_cycles"] == 0 and report["held_reasons"] == {}
    assert report["max_deviation_mm"] <= IK_MM and report["max_deviation_deg"] <= IK_DEG
    assert report["step_us"]["median"] > 0
    assert "robot joints: limit-switch margin down to" in run.stdout


def test_the_bare_stand_in_is_still_there(tmp_path):
    run = run_headless(demo_command("--robot", "pose"), tmp_path / "demo", 3.0, 180)
    assert run.returncode == 0, run.stderr
    out = tmp_path / "demo" / "latest"
    summary = json.loads((out / "summary.json").read_text())
    executed = read_recording(out / "executed.csv")
    assert "A1" not in executed.extra and summary["executed"]["kinematic"] is False
    assert summary["robot"]["kinematic"] is False
    assert "robot (pose stand-in, no joints)" in run.stdout


def test_a_robot_kind_that_does_not_exist_is_refused(tmp_path):
    run = run_headless(demo_command("--robot", "arm"), tmp_path / "demo", 3.0, 60)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1] == (
        "error: --robot must be one of joints, pose, got 'arm'"
    )


def test_a_robot_started_at_its_reach_holds_counts_and_never_jumps(tmp_path, monkeypatch):
    # Started 1 mm below where the flange, pointing down at X = 445 mm, puts A5 on its
    # +120 deg limit switch (Z = 1009.3 mm, tests/session/test_session_reach_tool.py): the
    # welder's first weave and tilt take A5 over it, so the robot cannot follow and holds.
    # (3 mm below, only the start-up's lurch onto the jerky first poses ever reached it;
    # the start-up now rejoins the hand without one.)
    real = _demo._robot_options
    start = (445.0, 0.0, 1008.3, 180.0, 0.0, 180.0)
    monkeypatch.setattr(_demo, "_robot_options", lambda *a: {**real(*a), "start_pose": start})
    out = tmp_path / "demo"
    run = CliRunner().invoke(
        app, ["demo", "--headless", "--duration", "8", "--output-dir", str(out)]
    )
    assert run.exit_code == 0, run.output
    run_dir = out / os.readlink(out / "latest")
    summary = json.loads((run_dir / "summary.json").read_text())
    executed = read_recording(run_dir / "executed.csv")
    joints = np.column_stack([executed.extra[f"A{i}"] for i in range(1, 7)])
    held = executed.extra["held"].astype(bool)
    report = summary["executed"]
    assert held.any() and report["held_cycles"] == int(held.sum())
    assert sum(report["held_reasons"].values()) == report["held_cycles"]
    assert "joint-limit" in report["held_reasons"], report["held_reasons"]
    assert "Software limit switch +A5" in report["first_hold"]
    assert f"held {report['held_cycles']} cycles" in run.output
    # it never passed the switch, never turned an axis faster than it can, and what it
    # reported is where its joints were, held or not
    assert joints[:, 4].max() <= UPPER[4] + 1e-6
    assert np.all(np.abs(np.diff(joints, axis=0)) / 0.004 <= SPEED + 1e-3)
    for pose, angles in zip(executed.poses[held], joints[held], strict=True):
        oracle = tcp_pose(angles)
        assert np.linalg.norm(pose[:3] - oracle[:3]) <= 10 * CSV_MM
    assert summary["robot"]["stop_reason"] == "duration"  # held, the run went on
