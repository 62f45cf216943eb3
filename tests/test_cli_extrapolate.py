"""``teleweld extrapolate`` end to end, on closed-form recordings written in the test.

The recording: a lateral weave y = Y0 + VY·t + A·sin(2πt/P) (noise-free) and a straight travel
z = Z0 + VZ·t + tremor (seeded white noise of known σ), 250 Hz over 30 s; x and the angles
drift slowly so that "holds the last measured value" is visible.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image
import numpy as np
import pytest
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.extrapolation import (
    ExtrapolationParams,
    NoPatternError,
    paper_method,
    sampled_acf_period,
)
from teleweld.recording import COLUMNS, read_recording, write_recording

T = 0.004  # sample time (s)
DURATION = 30.0  # recording length (s)
WINDOW = 15.0  # default fit window (s)
A, P, Y0, VY = 6.0, 1.2, 20.0, 0.5  # weave amplitude (mm), period (s), offset, speed
Z0, VZ, SIGMA_Z = 100.0, 2.0, 0.5  # travel offset (mm), speed (mm/s), tremor σ (mm)
OMEGA = 2 * math.pi / P


def y_true(t: np.ndarray) -> np.ndarray:
    return Y0 + VY * t + A * np.sin(OMEGA * t)


def other_axes(t: np.ndarray) -> np.ndarray:
    """x, a, b, c: slow drifts, so the last value differs from every earlier one."""
    return np.column_stack(
        [50.0 + 0.1 * np.sin(0.3 * t), 10.0 + 0.01 * t, -5.0 + 0.2 * np.sin(t), 90.0 - 0.02 * t]
    )


def make_poses(t: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rest = other_axes(t)
    z = Z0 + VZ * t + rng.normal(0.0, SIGMA_Z, t.size)
    return np.column_stack([rest[:, 0], y_true(t), z, rest[:, 1:]])


def uniform_times(rate_hz: float, duration_s: float) -> np.ndarray:
    return np.arange(round(duration_s * rate_hz) + 1) / rate_hz


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("recordings")
    out: dict[str, Path] = {}
    t = uniform_times(250.0, DURATION)
    out["rec"] = folder / "rec.csv"
    write_recording(out["rec"], t, make_poses(t), comments=["closed form, 250 Hz"])
    t50 = uniform_times(50.0, DURATION)
    out["rec50"] = folder / "rec50.csv"
    write_recording(out["rec50"], t50, make_poses(t50, seed=1))
    short = uniform_times(250.0, 10.0)
    out["short"] = folder / "short.csv"
    write_recording(out["short"], short, make_poses(short))
    # A weave of period 2 s: in a 5 s fit window only 2.5 periods, the amplitude needs 3.
    slow = np.column_stack(
        [np.zeros((t.size, 1)), 8.0 * np.sin(math.pi * t), t, np.zeros((t.size, 3))]
    )
    out["slow"] = folder / "slow.csv"
    write_recording(out["slow"], t, slow)
    out["step"] = folder / "step.csv"
    write_recording(out["step"], t, step_poses(t))
    return out


def step_poses(t: np.ndarray) -> np.ndarray:
    """y holds, then jumps by 100 mm one second before the end: no period, but far off a line."""
    poses = np.zeros((t.size, 6))
    poses[:, 1] = np.where(t > DURATION - 1.0, 100.0, 0.0)
    poses[:, 2] = Z0 + VZ * t
    return poses


def run(*args: str):
    """Run ``teleweld extrapolate`` with the paper's method unless another is named.

    These tests hold the paper's method to its closed-form behaviour; the default method's
    CLI behaviour is tested in tests/extrapolation/test_extrapolation_improved.py.
    """
    args = tuple(map(str, args))
    if "--method" not in args:
        args = (*args, "--method", "paper")
    return CliRunner().invoke(app, ["extrapolate", *args])


def stderr_of(result) -> str:
    """stderr on its own where click keeps it apart (>= 8.2), else the mixed output."""
    try:
        return result.stderr
    except ValueError:  # click < 8.2 without mix_stderr=False
        return result.output


def json_summary(result) -> dict:
    assert result.exit_code == 0, (result.output, result.exception)
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1, result.stdout
    summary = json.loads(lines[0])
    assert isinstance(summary, dict)
    return summary


def window_times(end: float) -> np.ndarray:
    n = round(WINDOW / T)  # ExtrapolationParams.fit_window_samples
    return end - (n - 1 - np.arange(n)) * T


def first_data_line(path: Path) -> str:
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            return line
    raise AssertionError("no header")


# --------------------------------------------------------------------------- good input


def test_json_summary_and_output_file(files, tmp_path):
    out = tmp_path / "out.csv"
    duration = 2.0
    summary = json_summary(run(files["rec"], "-o", out, "--json", "--duration", duration))

    assert summary["mode"] == "pattern"
    assert summary["sample_time_s"] == T
    assert summary["fit_window_s"] == WINDOW
    assert summary["at_s"] == DURATION
    assert summary["resampled"] is False
    assert summary["source_rate_hz"] == pytest.approx(250.0, rel=1e-6)
    keys = {"mode", "residual_rms_mm", "slope_mm_per_s", "period_s", "gain", "offset_mm"}
    y, z = summary["axes"]["y"], summary["axes"]["z"]
    assert keys <= set(y) and keys <= set(z)

    # The weave axis: a pattern whose period is the sine's within one sample.
    assert y["mode"] == "pattern"
    assert abs(y["period_s"] - P) <= T + 1e-12
    rec = read_recording(files["rec"])
    tw = window_times(DURATION)
    assert np.allclose(rec.t[-tw.size :], tw, atol=1e-9)
    window = rec.poses[-tw.size :]
    # Least squares oracle on the noise-free closed form (only the CSV's 6-decimal rounding,
    # σ = 0.29 µm, is noise here): slope, and the residual RMS that decides line or pattern.
    slope_y, icpt_y = np.polyfit(tw - DURATION, y_true(tw), 1)
    assert y["slope_mm_per_s"] == pytest.approx(slope_y, abs=1e-6)
    rms_y = np.sqrt(np.mean((window[:, 1] - (icpt_y + slope_y * (tw - DURATION))) ** 2))
    assert y["residual_rms_mm"] == pytest.approx(rms_y, rel=1e-6)
    assert y["residual_rms_mm"] == pytest.approx(A / math.sqrt(2), rel=0.01)  # sine RMS
    # Gain and offset of a noise-free sine: the sampled extremes and the spline's differ by the
    # spline's interpolation error, (5/384)·(P/10 in rad)⁴·A = 12 µm, far inside 1 % / 50 µm.
    assert y["gain"] == pytest.approx(1.0, abs=0.01)
    assert abs(y["offset_mm"]) <= 0.05

    # The travel axis: a line whose slope is VZ within its statistical error, the standard
    # error of a least-squares slope under white noise: σ / sqrt(Σ (t − t̄)²) ≈ 1.9 µm/s.
    assert z["mode"] == "line"
    assert z["period_s"] is None
    assert z["gain"] == 1.0 and z["offset_mm"] == 0.0
    slope_se = SIGMA_Z / math.sqrt(np.sum((tw - tw.mean()) ** 2))
    assert abs(z["slope_mm_per_s"] - VZ) <= 4 * slope_se
    assert z["residual_rms_mm"] == pytest.approx(SIGMA_Z, rel=0.05)  # 3751 samples: ±2.3 %

    # OUT.csv: same header, starts one sample after T, lasts `duration`.
    assert first_data_line(out) == ",".join(COLUMNS)
    result = read_recording(out)
    rows = round(duration / T)
    assert result.t.size == rows == summary["samples"]
    assert result.t[0] == pytest.approx(DURATION + T, abs=1e-9)
    assert result.t[-1] == pytest.approx(DURATION + duration, abs=1e-9)
    np.testing.assert_allclose(np.diff(result.t), T, atol=2e-6)  # 6 decimals
    # x, a, b, c hold the last measured values (both files written with 6 decimals).
    last = rec.poses[-1]
    for index in (0, 3, 4, 5):
        np.testing.assert_array_equal(result.poses[:, index], last[index])
    # z continues the fitted line: true line within the slope and intercept errors.
    z_line = Z0 + VZ * result.t
    intercept_se = SIGMA_Z * math.sqrt(
        1 / tw.size + (DURATION - tw.mean()) ** 2 / np.sum((tw - tw.mean()) ** 2)
    )
    assert np.max(np.abs(result.poses[:, 2] - z_line)) <= 4 * (intercept_se + slope_se * duration)


def test_at_in_the_middle_continues_the_true_signal(files, tmp_path):
    out = tmp_path / "out.csv"
    at, duration = 20.0, 5.0
    summary = json_summary(
        run(files["rec"], "-o", out, "--at", at, "--duration", duration, "--json")
    )
    assert summary["at_s"] == at
    result = read_recording(out)
    assert result.t.size == round(duration / T)
    assert result.t[0] == pytest.approx(at + T, abs=1e-9)
    assert result.t[-1] == pytest.approx(at + duration, abs=1e-9)

    period = summary["axes"]["y"]["period_s"]
    assert abs(period - P) <= T + 1e-12
    s = result.t - at
    tw = window_times(at)
    slope_error = abs(np.polyfit(tw - at, y_true(tw), 1)[0] - VY)
    # Error budget of the continuation at s seconds after T, for a noise-free weave:
    # - period: each wrap of the spline slips the phase by |P̂ − P|, and closing the last
    #   period over P̂ instead of P adds one such slip; the sine moves at most A·ω per unit
    #   phase, so ≤ A·ω·|P̂ − P|·(s/P̂ + 1) (0 if P̂ = P; ≤ 0.65 mm at 5 s for one sample);
    # - leakage: over a window that is not a whole number of periods, the least-squares line
    #   takes up part of the sine: the slope error (oracle above) grows over s, and the
    #   residual's trend is repeated per period: ≤ |Δslope|·(s + P̂);
    # - shape: spline interpolation with 10 points per period, (5/384)·(2π/10)⁴·A = 12 µm,
    #   gain/offset from sampled extremes and the blend of the last sample, each a few µm:
    #   50 µm for all of them.
    bound = A * OMEGA * abs(period - P) * (s / period + 1) + slope_error * (s + period) + 0.05
    error = np.abs(result.poses[:, 1] - y_true(result.t))
    assert np.all(error <= bound), float(np.max(error / bound))
    # The first sample continues the measured one: within one sample's motion of the truth.
    assert error[0] <= A * OMEGA * T + VY * T + 0.05


def test_50_hz_recording_is_resampled(files, tmp_path):
    summary = json_summary(run(files["rec50"], "-o", tmp_path / "out.csv", "--json"))
    assert summary["resampled"] is True
    assert summary["source_rate_hz"] == pytest.approx(50.0, rel=1e-6)
    assert summary["axes"]["y"]["mode"] == "pattern"
    assert abs(summary["axes"]["y"]["period_s"] - P) <= 2 * T + 1e-12
    assert summary["axes"]["z"]["mode"] == "line"
    # Resampling interpolates, it does not smooth: the tremor stays in z's residual.
    assert summary["axes"]["z"]["residual_rms_mm"] == pytest.approx(SIGMA_Z, rel=0.1)


def test_a_gap_inside_the_fit_window_is_named_and_a_50_hz_camera_is_none(files, tmp_path):
    """A second without samples inside the window was bridged silently ("resampled from
    250.0 Hz to 250 Hz"); a 50 Hz recording's 20 ms steps, or a dropped frame, are no gap."""
    teleweld = ("--method", "teleweld")  # the gap check is the command's, whatever the method
    t = uniform_times(250.0, DURATION)
    keep = (t <= 20.0) | (t >= 21.0)  # no sample strictly between 20 and 21 s
    gap = tmp_path / "gap.csv"
    write_recording(gap, t[keep], make_poses(t)[keep])
    result = run(gap, "-o", tmp_path / "out.csv", *teleweld)
    assert result.exit_code == 0, result.output
    assert "has no sample for 1.000 s inside the fit window (t=20 to 21 s)" in stderr_of(result)
    assert "interpolated onto the 250 Hz grid where it has no sample" in result.stdout
    summary = json_summary(run(gap, "-o", tmp_path / "out.csv", "--json", *teleweld))
    assert summary["gaps_s"] == [[pytest.approx(20.0), pytest.approx(21.0)]]
    assert (
        json_summary(run(gap, "-o", tmp_path / "o.csv", "--at", 19.0, "--json", *teleweld))[
            "gaps_s"
        ]
        == []
    )
    t50 = uniform_times(50.0, DURATION)
    dropped = np.ones(t50.size, dtype=bool)
    dropped[[1000, 1200, 1201]] = False  # one and two lost frames: 40 and 60 ms
    camera = tmp_path / "camera.csv"
    write_recording(camera, t50[dropped], make_poses(t50)[dropped])
    summary = json_summary(run(camera, "-o", tmp_path / "out.csv", "--json", *teleweld))
    assert summary["gaps_s"] == [] and summary["resampled"] is True


def test_text_summary_and_plot(files, tmp_path):
    figure = tmp_path / "fig.png"
    result = run(files["rec"], "-o", tmp_path / "out.csv", "--plot", figure, "--duration", 3)
    assert result.exit_code == 0, (result.output, result.exception)
    assert "mode: pattern" in result.stdout
    assert "wrote 750 samples (3 s at 4 ms)" in result.stdout
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = matplotlib.image.imread(figure)
    assert image.ndim == 3 and image.shape[2] in (3, 4)
    assert image.shape[0] > 100 and image.shape[1] > 100
    assert np.ptp(image[..., :3]) > 0  # not a blank canvas


# --------------------------------------------------------------------------- bad input


def bad_text(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text(body, encoding="utf-8")
    return path


HEADER = ",".join(COLUMNS)

BAD_FILES = {
    "missing column": ("# comment\nt,x,y,a,b,c\n0,0,0,0,0,0\n", ["line 2", "missing column 'z'"]),
    "non-monotonic time": (
        f"{HEADER}\n0,0,0,0,0,0,0\n0.008,0,0,0,0,0,0\n\n0.004,0,0,0,0,0,0\n",
        ["line 5", "before the previous sample's", "times must increase"],
    ),
    "duplicate time": (
        f"# c\n{HEADER}\n0,0,0,0,0,0,0\n0,1,1,1,1,1,1\n",
        ["line 4", "duplicate time 0 s", "also on line 3"],
    ),
    "nan": (f"{HEADER}\n0,0,0,0,0,0,0\n0.004,0,nan,0,0,0,0\n", ["line 3", "'y'", "finite"]),
}


def assert_clean_failure(result, fragments: list[str]) -> str:
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output
    err = stderr_of(result)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_recording(tmp_path, case):
    body, fragments = BAD_FILES[case]
    path = bad_text(tmp_path, body)
    assert_clean_failure(run(path, "-o", tmp_path / "out.csv"), [str(path), *fragments])
    assert not (tmp_path / "out.csv").exists()


def test_too_little_data_for_the_window(files, tmp_path):
    line = assert_clean_failure(
        run(files["short"], "-o", tmp_path / "out.csv"),
        # 0, 4 ms, …, 10 s: 2501 samples of 4 ms; 15 s of them are 3750.
        [
            "recording has 2501 samples (10.004 s at 4 ms) up to t=10 s",
            "the fit window needs 3750 samples (15 s at 4 ms)",
        ],
    )
    assert str(files["short"]) in line


def test_too_little_data_for_the_amplitude(files, tmp_path):
    # Period 2 s (500 samples of 4 ms) in a 5 s window (1250 samples): 2.5 periods, 3 needed;
    # every count of samples is said in seconds too.
    assert_clean_failure(
        run(files["slow"], "-o", tmp_path / "out.csv", "--fit-window", 5),
        [
            "axis y: the fit window of 1250 samples (5 s at 4 ms)",
            "holds 2.5 periods of 500 samples (2 s at 4 ms)",
            "the amplitude needs the last 3",
        ],
    )


def test_too_few_periods_for_the_acf_spline_rhythm(files, tmp_path):
    # The same window for --method acf-spline: a period of 2 s needs 3 of them (6 s) in 5 s.
    assert_clean_failure(
        run(files["slow"], "-o", tmp_path / "out.csv", "--fit-window", 5, "--method", "acf-spline"),
        ["a period of 500 samples (2 s at 4 ms)", "the window has 1250 samples (5 s at 4 ms)"],
    )


def test_the_duration_written_is_said_in_whole_samples(files, tmp_path):
    # 3.001 s is 750.25 samples of 4 ms: 750 are written, which cover 3 s, not 3.001 s.
    out = tmp_path / "out.csv"
    result = run(files["rec"], "-o", out, "--duration", 3.001)
    assert result.exit_code == 0, result.output
    written = read_recording(out)
    assert written.t.size == 750
    assert written.t[-1] - written.t[0] == pytest.approx(749 * T)
    assert f"wrote 750 samples (3 s at 4 ms) to {out}" in result.stdout


def test_no_periodic_pattern(files, tmp_path):
    # The library itself, on the same window: above the tremor threshold but no ACF peak.
    params = ExtrapolationParams()
    t = uniform_times(250.0, DURATION)
    window = step_poses(t)[-params.fit_window_samples :]
    tw = window_times(DURATION)
    residual = window[:, 1] - np.polyval(np.polyfit(tw, window[:, 1], 1), tw)
    assert np.sqrt(np.mean(residual**2)) > 5 * params.tremor_threshold_mm
    # Independent truth: the full ACF (numpy.correlate) has no local maximum past lag 0.
    psi = np.correlate(residual, residual, "full")[residual.size - 1 :][: params.acf_horizon + 1]
    inner = psi[1:-1]
    assert not np.any((inner > psi[:-2]) & (inner >= psi[2:]))
    with pytest.raises(NoPatternError):
        sampled_acf_period(
            residual, horizon=params.acf_horizon, probe_spacing=params.probe_spacing, sample_time=T
        )
    with pytest.raises(NoPatternError, match="axis y"):
        paper_method(params).fit(window)

    assert_clean_failure(
        run(files["step"], "-o", tmp_path / "out.csv"),
        ["cannot extrapolate at t=30 s", "axis y", "no periodic pattern"],
    )


@pytest.mark.parametrize("at", ["31", "-1", "inf"])
def test_at_outside_the_recording(files, tmp_path, at):
    assert_clean_failure(
        run(files["rec"], "-o", tmp_path / "out.csv", "--at", at),
        ["is outside the recording (0 to 30 s)"],
    )


@pytest.mark.parametrize("duration", ["-1", "0", "nan", "1e9"])
def test_duration_must_be_positive_and_at_most_an_hour(files, tmp_path, duration):
    # 1e9 s asked numpy for 1.8 TiB and ended in a MemoryError traceback
    assert_clean_failure(
        run(files["rec"], "-o", tmp_path / "out.csv", "--duration", duration),
        ["--duration must be in (0, 3600] s"],
    )


def test_unknown_method(files, tmp_path):
    assert_clean_failure(
        run(files["rec"], "-o", tmp_path / "out.csv", "--method", "magic"),
        ["--method 'magic' is unknown", "choose one of", "paper"],
    )


def test_bad_threshold(files, tmp_path):
    assert_clean_failure(
        run(files["rec"], "-o", tmp_path / "out.csv", "--threshold", "-1"),
        ["--threshold must be in [0, 1000]"],  # the option, not the parameter's field name
    )
    assert_clean_failure(
        run(files["rec"], "-o", tmp_path / "out.csv", "--fit-window", "0"),
        ["--fit-window must be in (0, 3600]"],
    )


def test_missing_file(tmp_path):
    path = tmp_path / "nope.csv"
    assert_clean_failure(run(path, "-o", tmp_path / "out.csv"), [f"{path}: no such file"])


def test_at_nan_is_a_clean_error(files, tmp_path):
    assert_clean_failure(run(files["rec"], "-o", tmp_path / "out.csv", "--at", "nan"), ["--at"])


def test_duration_shorter_than_a_sample_is_not_silently_empty(files, tmp_path):
    out = tmp_path / "out.csv"
    result = run(files["rec"], "-o", out, "--duration", "0.001")
    if result.exit_code == 0:
        assert read_recording(out).t.size >= 1
    else:
        assert_clean_failure(result, ["--duration"])


@pytest.mark.parametrize(
    "args",
    [
        ["extrapolate", "REC", "-o", "/dev/null/out.csv"],
        ["extrapolate", "REC", "-o", "OUT", "--plot", "/dev/null/fig.png"],
        ["simulate", "-o", "/dev/null/rec.csv"],
        ["session", "-o", "/dev/null/s.csv"],
        ["evaluate", "--suite", "smoke", "-o", "/dev/null/report"],
    ],
)
def test_an_output_that_cannot_be_written_is_one_error_line_before_any_work(files, tmp_path, args):
    args = [str(files["rec"]) if a == "REC" else str(tmp_path / "o.csv") if a == "OUT" else a
            for a in args]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert_clean_failure(result, ["cannot write", "/dev/null is not a folder"])


def test_a_recording_of_exactly_15_s_at_250_hz_fills_the_window(tmp_path):
    # 3750 samples at 0, 4 ms, …, 14.996 s: 3750 cycles of 4 ms, the fit window exactly.
    t = np.arange(3750) * T
    path = tmp_path / "exact.csv"
    write_recording(path, t, make_poses(t))
    summary = json_summary(run(path, "-o", tmp_path / "out.csv", "--json"))
    assert summary["at_s"] == pytest.approx(14.996)
    assert summary["fit_window_s"] == WINDOW
    short = tmp_path / "short.csv"
    write_recording(short, t[1:], make_poses(t[1:]))
    assert_clean_failure(
        run(short, "-o", tmp_path / "out2.csv"),
        ["recording has 3749 samples (14.996 s at 4 ms)", "needs 3750 samples (15 s at 4 ms)"],
    )
