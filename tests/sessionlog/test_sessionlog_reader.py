"""read_session and export_csv against the closed-form session of conftest.py."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.recording import read_recording
from teleweld.sessionlog import (
    HealthLevel,
    SessionLogError,
    SessionLogWriter,
    abc_from_quaternions,
    angular_velocity_from_abc_rates,
    export_csv,
    quaternion_from_abc,
    read_session,
)


def test_read_session_gives_the_closed_forms(written_log, synthetic):
    path, writer = written_log
    s = synthetic
    log = read_session(path)
    assert not log.truncated and log.problem is None
    assert log.counts == writer.counts
    c = log.cycles
    np.testing.assert_allclose(c.t, s.cycle_t, rtol=0, atol=0.6e-9)
    np.testing.assert_array_equal(c.cycle, np.arange(s.cycle_t.size))
    np.testing.assert_array_equal(c.state, s.state)
    np.testing.assert_allclose(c.command[:, :3], s.command[:, :3], rtol=0, atol=1e-12)
    # angle A runs from 150 to 190 deg: read back unwrapped, so equal to the truth
    assert s.command[:, 3].max() > 180
    np.testing.assert_allclose(c.command[:, 3:], s.command[:, 3:], rtol=0, atol=1e-9)
    np.testing.assert_allclose(c.hand[s.hand_valid], s.hand[s.hand_valid], rtol=0, atol=1e-9)
    assert np.all(np.isnan(c.hand[~s.hand_valid]))
    np.testing.assert_array_equal(c.margin_mm[s.hand_valid], s.margin[s.hand_valid])
    np.testing.assert_array_equal(c.near_edge, s.hand_valid & (s.margin < 30.0))
    np.testing.assert_array_equal(c.compute_us, s.compute_us)
    np.testing.assert_allclose(c.command_velocity[:, :3], s.command_rate[:, :3], rtol=0, atol=1e-12)
    # frames are exact
    np.testing.assert_array_equal(log.frames.poses, s.frame_pose)
    np.testing.assert_array_equal(log.frames.sender_time, s.frame_sender)
    np.testing.assert_allclose(log.frames.t, s.frame_t, rtol=0, atol=0.6e-9)
    np.testing.assert_allclose(log.presses.t, s.press_t, rtol=0, atol=0.6e-9)
    assert [(round(e.t, 6), e.details["to"]) for e in log.events] == [
        (round(t, 6), state) for t, state in s.state_changes
    ]
    assert [a.kind for a in log.alarms] == ["workspace"] * 3
    (fit,) = log.fits
    assert fit.axes == ("y", "z") and math.isclose(fit.details["period_s"], 1 / 1.1)
    assert len(log.diagnostics) == 60
    assert log.diagnostics[0].statuses[1].level is HealthLevel.WARN
    assert log.diagnostics[0].statuses[1].hardware_id == "camera"
    assert log.metadata["teleweld"]["method"] == "teleweld"


def test_angular_velocity_matches_the_rotation_derivative():
    """ω from the closed form equals (R(t+h)·R(t)ᵀ) as a rotation vector over h (scipy)."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        abc = rng.uniform(-170, 170, 3) * np.array([1, 0.5, 1])
        rates = rng.uniform(-30, 30, 3)
        h = 1e-6
        r0 = Rotation.from_euler("ZYX", abc, degrees=True)
        r1 = Rotation.from_euler("ZYX", abc + rates * h, degrees=True)
        numeric = (r1 * r0.inv()).as_rotvec() / h
        ours = angular_velocity_from_abc_rates(*abc, *rates)
        np.testing.assert_allclose(ours, numeric, rtol=0, atol=1e-6)


def test_quaternions_match_scipy_and_invert():
    rng = np.random.default_rng(3)
    abc = np.column_stack(
        [rng.uniform(-179, 179, 200), rng.uniform(-89, 89, 200), rng.uniform(-179, 179, 200)]
    )
    ours = np.array([quaternion_from_abc(*row) for row in abc])
    truth = Rotation.from_euler("ZYX", abc, degrees=True).as_quat()
    np.testing.assert_allclose(ours, truth, rtol=0, atol=1e-15)
    back = np.array([abc_from_quaternions(q[None])[0] for q in ours])
    np.testing.assert_allclose(back, abc, rtol=0, atol=1e-9)


def test_export_csv_writes_recordings(written_log, synthetic, tmp_path):
    path, _ = written_log
    files = export_csv(path, tmp_path / "csv")
    assert {f.name for f in files} == {
        "session.csv",
        "cycles.csv",
        "frames.csv",
        "presses.csv",
        "events.csv",
        "alarms.csv",
        "link.csv",
        "fits.csv",
        "diagnostics.csv",
    }
    session = read_recording(tmp_path / "csv" / "session.csv")
    np.testing.assert_allclose(session.t, synthetic.cycle_t, atol=1e-6)
    np.testing.assert_allclose(session.poses, synthetic.command, atol=1e-6)
    frames = read_recording(tmp_path / "csv" / "frames.csv")
    np.testing.assert_array_equal(frames.poses, synthetic.frame_pose)  # repr: exact
    np.testing.assert_array_equal(frames.extra["seq"], np.arange(3000))
    header = (tmp_path / "csv" / "session.csv").read_text().splitlines()[1]
    assert header == "t,x,y,z,a,b,c,state,hand_x,hand_y,hand_z,hand_a,hand_b,hand_c"
    lost = [
        line
        for line in (tmp_path / "csv" / "session.csv").read_text().splitlines()[2:]
        if line.endswith(",,,,,,")
    ]
    assert len(lost) == 250


def test_cli_export(written_log, tmp_path):
    path, _ = written_log
    result = CliRunner().invoke(app, ["export", str(path), "--csv", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "session.csv").exists()
    assert "15000 cycles" in result.output
    # every table it wrote is named where a user looks: --help and the README's row
    tables = sorted(p.stem for p in (tmp_path / "out").glob("*.csv"))
    helped = " ".join(CliRunner().invoke(app, ["export", "--help"]).output.split())
    readme = (Path(__file__).parents[2] / "README.md").read_text(encoding="utf-8")
    row = next(line for line in readme.splitlines() if line.startswith("| `teleweld export"))
    for table in tables:
        assert table in helped and table in row, table


def test_cli_export_names_a_bad_file(tmp_path):
    bad = tmp_path / "not.mcap"
    bad.write_text("t,x,y,z,a,b,c\n")
    result = CliRunner().invoke(app, ["export", str(bad), "--csv", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "not.mcap" in result.output and "MCAP" in result.output


def test_read_session_refuses_what_is_not_a_log(tmp_path):
    with pytest.raises(SessionLogError, match=r"missing\.mcap: cannot read the file"):
        read_session(tmp_path / "missing.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\nnonsense")
    with pytest.raises(SessionLogError, match=r"bad\.mcap: not a readable MCAP"):
        read_session(bad)


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_every_compression_reads_back(tmp_path, compression):
    path = tmp_path / f"{compression}.mcap"
    writer = SessionLogWriter.open(path, compression=compression, chunk_size=4096)
    t = 0.004 * np.arange(500)
    y = 50 * np.sin(2 * np.pi * 0.7 * t)
    for k in range(t.size):
        writer.write_cycle(t[k], cycle=k, state="tracking", command=[0, y[k], 0, 0, 0, 0])
    writer.close()
    log = read_session(path)
    assert not log.truncated
    np.testing.assert_allclose(log.cycles.command[:, 1], y, rtol=0, atol=1e-12)
