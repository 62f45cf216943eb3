"""The offline session: welder → camera → filter → controller, end to end."""

import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.control import ControllerParams, InputBox
from teleweld.extrapolation import ExtrapolationParams
from teleweld.recording import read_recording, write_recording
from teleweld.session import (
    SessionWelder,
    plot_session,
    reposition_profile,
    run_session,
    simulate_welder_session,
    write_session_csv,
)

T = 0.004


@pytest.fixture(scope="module")
def session():
    welder = SessionWelder(duration_s=60.0, handover_times=(25.0,), seed=3)
    return simulate_welder_session(welder, (25.0, 45.0))


def test_states_follow_the_papers_experiment(session):
    sections = [s["state"] for s in session.sections()]
    assert sections == ["tracking", "extrapolating", "resuming", "tracking"]
    assert session.presses == (25.0, 45.0)
    # The press to take over waits for the holding position, at most one period.
    taken = session.sections()[2]["start_s"]
    assert 45.0 <= taken <= 45.0 + 1.6


def test_hand_moves_back_to_the_middle_of_the_box(session):
    box = InputBox()
    weld = session.weld
    at_press = np.searchsorted(weld.t, 25.0)
    after = np.searchsorted(weld.t, 25.0 + 0.5 + 3.0 + 0.5)
    margin_at_press = box.distance_to_wall(weld.truth[at_press, :3])
    assert margin_at_press < box.warning_margin_mm  # the welder pressed near the wall
    # After the move the hand's travel coordinate is back at the middle (±2 s of travel).
    assert abs(weld.truth[after, 2] - box.center[2]) < 2.0 * 2 + 6.0


def test_robot_never_jumps_and_keeps_the_limits(session):
    # Independent of the limiter: the robot's steps are bounded by the hand's own steps
    # (filtered camera input) during tracking, and each switch is smooth by a second
    # difference computed here from the commanded path.
    hand = session.hand[:, :3]
    live = np.all(np.isfinite(hand), axis=1)
    hand_step = np.linalg.norm(np.diff(hand[live], axis=0), axis=1).max()
    step = np.linalg.norm(np.diff(session.command[:, :3], axis=0), axis=1)
    assert step[100:].max() <= 1.2 * hand_step  # past the start from rest
    assert np.all(np.isfinite(session.command))
    second = np.linalg.norm(np.diff(session.command[:, :3], n=2, axis=0), axis=1)
    typical = np.percentile(second, 99)
    for section in session.sections()[1:]:
        s = section["start"]
        assert second[s - 2 : s + 2].max() <= 2.0 * typical


def test_resume_press_comes_at_the_holding_position(session):
    # Recompute the lateral deviations of hand and robot where the resumption started.
    i = session.sections()[2]["start"]
    fit = next(e.details for e in session.events if e.kind == "fit")
    window = round(fit["axes"]["y"]["period_s"] / T)
    travel = np.array([fit["axes"]["y"]["slope_mm_per_s"], fit["axes"]["z"]["slope_mm_per_s"]])
    lateral = np.array([-travel[1], travel[0]]) / np.linalg.norm(travel)
    robot = (session.command[i - 1, 1:3] - session.command[i - window : i, 1:3].mean(0)) @ lateral
    # The controller checks before it stores this cycle's hand: its last hand is i - 1.
    hand = (session.hand[i - 1, 1:3] - session.hand[i - window : i, 1:3].mean(0)) @ lateral
    assert abs(robot - hand) <= 0.3 + 1e-9


def test_reposition_profile_is_a_smooth_step():
    t = np.linspace(0, 4, 4001)
    s = reposition_profile(t, 1.0, 2.0)
    assert s[0] == 0.0 and s[-1] == 1.0
    assert np.all(np.diff(s) >= 0)
    mid = np.searchsorted(t, 2.0)
    assert s[mid] == pytest.approx(0.5, abs=1e-9)  # symmetric: halfway at half time
    # C2: first and second derivatives vanish at both ends (quintic smoothstep).
    d1 = np.gradient(s, t)
    assert abs(d1[np.searchsorted(t, 1.0)]) < 1e-2 and abs(d1[np.searchsorted(t, 3.0)]) < 1e-2


def test_a_recording_drives_a_session_and_the_csv_reads_back(tmp_path):
    t = np.arange(0, 40.0, T)
    poses = np.zeros((t.size, 6))
    poses[:, 0] = 150.0
    poses[:, 1] = 6.0 * np.sin(2 * np.pi * t / 1.2)
    poses[:, 2] = 2.0 * t
    result = run_session(poses, (20.0, 30.0))
    assert [s["state"] for s in result.sections()][:3] == ["tracking", "extrapolating", "resuming"]
    path = tmp_path / "s.csv"
    write_session_csv(result, path)
    back = read_recording(path)
    np.testing.assert_allclose(back.poses, result.command, atol=1e-4)
    with path.open() as handle:
        rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    assert {r["state"] for r in rows} == {"tracking", "extrapolating", "resuming"}
    figure = tmp_path / "s.png"
    plot_session(result, figure)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_session_cli_with_a_recording_and_its_errors(tmp_path):
    t = np.arange(0, 30.0, T)
    poses = np.zeros((t.size, 6))
    poses[:, 1] = 6.0 * np.sin(2 * np.pi * t / 1.2)
    poses[:, 2] = 2.0 * t
    write_recording(tmp_path / "rec.csv", t, poses)
    runner = CliRunner()
    ok = runner.invoke(
        app,
        [
            "session",
            "--input",
            str(tmp_path / "rec.csv"),
            "--press",
            "18",
            "--press",
            "25",
            "-o",
            str(tmp_path / "out.csv"),
            "--json",
        ],
    )
    assert ok.exit_code == 0, ok.output
    for args, fragment in (
        (["--input", str(tmp_path / "rec.csv")], "--input needs at least one --press"),
        (["--input", str(tmp_path / "rec.csv"), "--press", "99"], "outside the recording"),
        (["--extrapolate-at", "50", "--resume-at", "40"], "must be positive and before"),
        (["--pattern", "spiral"], "--pattern must be one of"),
        (["--method", "magic"], "--method 'magic' is unknown"),
        (["--press", "20"], "--press needs --input"),
        (["--input", str(tmp_path / "rec.csv"), "--press", "25", "--press", "18"], "must increase"),
    ):
        bad = runner.invoke(app, ["session", "-o", str(tmp_path / "x.csv"), *args])
        assert bad.exit_code == 2, (args, bad.output)
        assert fragment in bad.stderr


def test_too_short_history_is_refused_in_a_session():
    t = np.arange(0, 20.0, T)
    poses = np.zeros((t.size, 6))
    poses[:, 1] = 6.0 * np.sin(2 * np.pi * t / 1.2)
    params = ControllerParams(extrapolation=ExtrapolationParams())
    result = run_session(poses, (5.0,), params)
    assert result.summary()["refusals"][0]["reason"].startswith("too little history")
    assert set(result.state) == {"tracking"}
