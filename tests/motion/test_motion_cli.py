"""``teleweld simulate``: files that read_recording accepts, with the truth columns."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.recording import read_recording

TRUTH = ["x_true", "y_true", "z_true", "a_true", "b_true", "c_true"]
runner = CliRunner()


def simulate(*args):
    return runner.invoke(app, ["simulate", *args])


def test_writes_a_recording_with_truth_columns(tmp_path):
    out = tmp_path / "rec.csv"
    result = simulate(
        "--pattern", "christmas-tree", "--duration", "5", "--seed", "7", "-o", str(out)
    )
    assert result.exit_code == 0, result.output
    rec = read_recording(out)
    assert len(rec.t) == 1251
    np.testing.assert_allclose(np.diff(rec.t), 0.004, atol=1e-9)
    assert set(TRUTH) <= set(rec.extra)
    comments = [line for line in out.read_text().splitlines() if line.startswith("#")]
    text = "\n".join(comments)
    for needle in (
        "kind=christmas-tree",
        "width_mm=12",
        "period_s=1.5",
        "travel_speed_mm_s=2",
        "direction_deg=0",
        "seed=7",
    ):
        assert needle in text


def test_truth_columns_are_the_closed_form_pattern(tmp_path):
    """--no-drift: y_true, z_true follow the documented Christmas-tree formula."""
    out = tmp_path / "tree.csv"
    result = simulate(
        "--pattern",
        "christmas-tree",
        "--duration",
        "6",
        "--no-drift",
        "--tremor",
        "0.3",
        "--wobble",
        "2.0",
        "-o",
        str(out),
    )
    assert result.exit_code == 0, result.output
    rec = read_recording(out)
    theta = 2 * math.pi * rec.t / 1.5
    y = 6.0 * np.tanh(2.0 * np.sin(theta)) / math.tanh(2.0)
    z = 2.0 * rec.t + 2.0 * np.sin(2 * theta)
    np.testing.assert_allclose(rec.extra["y_true"], y, atol=2e-6)  # 6 digits in the file
    np.testing.assert_allclose(rec.extra["z_true"], z, atol=2e-6)
    truth = np.column_stack([rec.extra[c] for c in TRUTH])
    error = rec.poses[:, :3] - truth[:, :3]
    # 6 s are too short for the 1 Hz wobble to be exact: a loose statistical bound
    np.testing.assert_allclose(np.sqrt(np.mean(error**2, axis=0)), math.hypot(0.3, 2.0), rtol=0.3)


def test_camera_writes_50_hz_frames(tmp_path):
    out = tmp_path / "cam.csv"
    result = simulate("--pattern", "zigzag", "--duration", "10", "--camera", "-o", str(out))
    assert result.exit_code == 0, result.output
    rec = read_recording(out)
    assert set([*TRUTH, "t_capture"]) <= set(rec.extra)
    frame = rec.t / 0.02
    np.testing.assert_allclose(frame, np.round(frame), atol=1e-6)
    assert 480 <= len(rec.t) <= 501
    assert np.abs(rec.extra["t_capture"] - rec.t).max() < 0.01


def test_same_seed_same_file(tmp_path):
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    for path, seed in ((a, "3"), (b, "3"), (c, "4")):
        assert simulate("--duration", "2", "--seed", seed, "-o", str(path)).exit_code == 0
    assert a.read_text() == b.read_text()
    assert a.read_text() != c.read_text()


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--pattern", "spiral"], "--pattern must be one of"),
        (["--duration", "-5"], "--duration must be in"),
        (["--duration", "0"], "--duration must be in"),
        (["--wobble", "-1"], "--wobble must be in"),
        (["--tremor", "99"], "--tremor must be in"),
        (["--seed", "-1"], "--seed must be"),
        (["--pattern", "line", "--width", "4"], "--width must be 0"),
        (["--period", "0"], "--period must be in"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path, args, needle):
    result = simulate(*args, "-o", str(tmp_path / "x.csv"))
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ") and needle in lines[0]
    assert not (tmp_path / "x.csv").exists()
