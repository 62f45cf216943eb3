"""The former default method ("acf-spline", ACF period and folded spline) against closed forms."""

import json
import math

import numpy as np
import pytest
from scipy import signal as sps
from typer.testing import CliRunner

from teleweld.cli import app
from teleweld.extrapolation import (
    ExtrapolationParams,
    Extrapolator,
    JointDecision,
    NoPatternError,
    PerAxisDecision,
    PeriodEstimate,
    acf_spline_method,
    fundamental_lag,
    make_method,
    paper_method,
    principal_rms,
    refine_period,
)
from teleweld.recording import write_recording

T = 0.004
N = 3751


def _time(n=N):
    return (np.arange(n) - (n - 1)) * T


def _poses(y, z, x=None):
    poses = np.zeros((len(y), 6))
    poses[:, 0] = 150.0 if x is None else x
    poses[:, 1] = y
    poses[:, 2] = z
    poses[:, 3:] = (1.0, 15.0, -3.0)
    return poses


@pytest.mark.parametrize("period", [250.0, 325.4, 375.0, 512.7])
@pytest.mark.parametrize("shape", ["sine", "triangle", "two-harmonic"])
def test_refined_period_is_exact_below_a_hundredth_of_a_sample(period, shape):
    k = np.arange(N)
    phase = 2 * np.pi * k / period
    signal = {
        "sine": np.sin(phase),
        "triangle": sps.sawtooth(phase + 0.5, 0.5),
        "two-harmonic": np.sin(phase) + 0.6 * np.cos(2 * phase + 0.4),
    }[shape]
    lag, confidence, peaks = refine_period(signal - signal.mean(), round(period) - 3)
    assert abs(lag - period) < 0.02  # 0.004 % of 512.7 samples
    assert confidence == pytest.approx(1.0, abs=0.01)
    assert peaks.size >= 2  # several multiples were used as lever arm


def test_refined_period_beats_the_integer_lag_by_far():
    # Raw ACF + integer lag (the paper) vs the refinement, on a sine of 1.3 s plus noise.
    rng = np.random.default_rng(8)
    period = 1.3 / T
    r = 5 * np.sin(2 * np.pi * np.arange(N) / period) + rng.normal(0, 0.3, N)
    paper = paper_method().period.estimate({"y": r}, ExtrapolationParams())["y"].lag
    lag, *_ = refine_period(r, paper)
    assert abs(lag - period) < 0.05 < abs(paper - period) + 0.05


def test_joint_decision_keeps_a_christmas_tree_whole():
    t = _time()
    y = 6.0 * np.tanh(2 * np.sin(2 * np.pi * t / 1.5))
    z = 2.0 * t + 2.0 * np.sin(4 * np.pi * t / 1.5)  # back-step RMS 1.41 mm < 3 mm
    residuals = {"y": y - y.mean(), "z": z - np.polyval(np.polyfit(t, z, 1), t)}
    paper = PerAxisDecision().decide(residuals, 3.0)
    joint = JointDecision().decide(residuals, 3.0)
    assert (paper["y"].mode, paper["z"].mode) == ("pattern", "line")  # the paper splits it
    assert joint["y"].mode == joint["z"].mode == "pattern"


def test_joint_decision_is_rotation_invariant_and_keeps_the_tremor_threshold():
    rng = np.random.default_rng(1)
    # Isotropic tremor of 2.5 mm per axis: a line (the distance RMS would be 3.54 mm).
    noise = {"y": rng.normal(0, 2.5, N), "z": rng.normal(0, 2.5, N)}
    assert JointDecision().decide(noise, 3.0)["y"].mode == "line"
    assert principal_rms(np.column_stack(list(noise.values()))) == pytest.approx(2.5, rel=0.05)
    # A 12 mm zigzag at 45 degrees: 3.46 mm along its direction, 2.45 mm per axis.
    t = _time()
    lateral = 6.0 * sps.sawtooth(2 * np.pi * t / 1.5, 0.5)
    diagonal = {"y": lateral / math.sqrt(2), "z": lateral / math.sqrt(2)}
    assert PerAxisDecision().decide(diagonal, 3.0)["y"].mode == "line"
    decision = JointDecision().decide(diagonal, 3.0)["y"]
    assert decision.mode == "pattern"
    assert decision.residual_rms_mm == pytest.approx(6.0 / math.sqrt(3), rel=0.01)


def _estimate(lag, spacing=10):
    return PeriodEstimate(
        lag=float(lag), sample_time=T, peak_ratio=1.0, probe_lags=np.arange(0, 2001, spacing)
    )


def test_fundamental_not_a_multiple_when_alternate_repetitions_differ():
    # Repetitions alternate slightly in amplitude: the signal repeats exactly only at 2P.
    k = np.arange(N)
    period = 300.0
    alternating = 1.0 + 0.08 * np.sign(np.sin(np.pi * k / period))
    r = alternating * np.sin(2 * np.pi * k / period)
    assert fundamental_lag(r, _estimate(2 * period)) == pytest.approx(period, abs=2)


def test_strong_second_harmonic_does_not_halve_the_period():
    k = np.arange(N)
    period = 400.0
    r = np.sin(2 * np.pi * k / period) + 2.0 * np.sin(4 * np.pi * k / period + 0.3)
    assert fundamental_lag(r, _estimate(period)) == period


def test_folded_least_squares_spline_removes_the_tremor_the_paper_keeps():
    errors = {"paper": [], "teleweld": []}
    for seed in range(4):
        rng = np.random.default_rng(seed)
        t = _time()

        def truth(t):
            return 6.0 * np.sin(2 * np.pi * t / 1.5) + 1.5 * np.sin(4 * np.pi * t / 1.5 + 1.0)

        y = truth(t) + rng.normal(0, 1.0, N)
        z = 2.0 * t + 3.0 * np.cos(2 * np.pi * t / 1.5) + rng.normal(0, 1.0, N)
        for name in errors:
            model = make_method(name).fit(_poses(y, z))
            late = model.horizon(np.arange(251, 1001))[:, 1]  # after the blend
            errors[name].append(np.sqrt(np.mean((late - truth(np.arange(251, 1001) * T)) ** 2)))
    # White tremor of 1 mm: the paper's spline keeps ~1 mm of it at each of its 10 points; the
    # least-squares fit over three periods (~1100 samples for 10 values) keeps ~0.1 mm.
    assert np.mean(errors["teleweld"]) < 0.5 * np.mean(errors["paper"])
    assert np.mean(errors["teleweld"]) < 0.3


def test_velocity_blend_continues_position_and_velocity():
    t = _time()
    period = 1.4

    def y_true(t):
        return 0.5 * t + 6.0 * np.sin(2 * np.pi * t / period)

    def z_true(t):
        return 2.0 * t + 4.0 * np.sin(4 * np.pi * t / period)

    def velocity(t):
        return np.array(
            [
                0.5 + 6.0 * 2 * np.pi / period * np.cos(2 * np.pi * t / period),
                2.0 + 4.0 * 4 * np.pi / period * np.cos(4 * np.pi * t / period),
            ]
        )

    poses = _poses(y_true(t), z_true(t))
    model = make_method("acf-spline").fit(poses)
    start = model.horizon(np.array([0.0, 1.0]))
    np.testing.assert_allclose(start[0], poses[-1], atol=1e-9)
    # The first step has the truth's velocity: the one-sided difference of the truth over
    # the first cycle, within 1 % of the speed.
    model_velocity = (start[1] - start[0])[1:3] / T
    true_step = np.array([y_true(T) - y_true(0), z_true(T) - z_true(0)]) / T
    assert np.linalg.norm(model_velocity - true_step) < 0.01 * np.linalg.norm(velocity(0.0))
    # The paper blends position only, and its travel axis (RMS 2.83 mm) is a line that jumps.
    paper = paper_method().fit(poses).horizon(np.array([0.0, 1.0]))
    assert abs(paper[0, 2] - poses[-1, 2]) > 0.01


def test_weak_rhythm_is_refused_with_its_confidence():
    rng = np.random.default_rng(3)
    # Band-limited noise far above the tremor threshold: large, but not periodic.
    b, a = sps.butter(2, [0.5, 2.0], btype="band", fs=1 / T)
    y = sps.lfilter(b, a, rng.normal(0, 40.0, N + 2000))[2000:]
    z = sps.lfilter(b, a, rng.normal(0, 40.0, N + 2000))[2000:]
    with pytest.raises(NoPatternError, match=r"no stable rhythm: ACF peak 0\.\d\d < 0\.30"):
        acf_spline_method().fit(_poses(y, z))


def test_one_period_for_both_axes_keeps_their_phase_for_ten_minutes():
    t = _time()
    y = 6.0 * np.sin(2 * np.pi * t / 1.37)
    z = 1.0 * t + 2.0 * np.sin(4 * np.pi * t / 1.37)
    model = acf_spline_method().fit(_poses(y, z))
    assert model.axis("y").period is model.axis("z").period
    k = np.arange(0, round(600 / T), 997)
    out = model.horizon(k)
    assert np.all(np.isfinite(out))
    # At any time, the lateral phase predicts the travel axis's back-step: z - line = f(y).
    tk = k * T
    z_line = model.axis("z").linear.intercept + model.axis("z").linear.slope * tk
    lateral_phase = np.arcsin(np.clip(out[:, 1] / 6.0, -1, 1))
    del lateral_phase
    period = model.axis("y").period.lag * T
    assert period == pytest.approx(1.37, rel=1e-4)
    expected_z = z_line + 2.0 * np.sin(4 * np.pi * tk / period)
    assert np.max(np.abs(out[k > 500, 2] - expected_z[k > 500])) < 0.1


def test_the_x_axis_is_extrapolated_on_request():
    t = _time()
    x = 150.0 + 3.0 * np.sin(2 * np.pi * t / 1.5)  # a pipe: the distance varies with the weave
    y = 6.0 * np.sin(2 * np.pi * t / 1.5)
    z = 2.0 * t
    model = make_method("acf-spline", axes=("x", "y", "z")).fit(_poses(y, z, x))
    k = np.arange(251, 1000)
    np.testing.assert_allclose(
        model.horizon(k)[:, 0], 150.0 + 3.0 * np.sin(2 * np.pi * k * T / 1.5), atol=0.05
    )
    # Without the option x is held: the paper exactly, the default after its motion has
    # been stopped smoothly (the blend's velocity term, gone after a few 1/λ samples).
    paper = paper_method().fit(_poses(y, z, x)).horizon(k)[:, 0]
    np.testing.assert_array_equal(paper, x[-1])
    held = make_method("acf-spline").fit(_poses(y, z, x)).horizon(k)[:, 0]
    np.testing.assert_allclose(held, x[-1], atol=1e-6)
    start = make_method("acf-spline").fit(_poses(y, z, x)).horizon(np.arange(2))[:, 0]
    assert start[1] - start[0] == pytest.approx(2 * (x[-1] - x[-2]) - (x[-2] - x[-3]), abs=1e-9)
    with pytest.raises(ValueError, match="axes must be distinct names among x, y, z"):
        Extrapolator(axes=("y", "a"))


def test_default_cli_method_is_teleweld_and_reports_confidence(tmp_path):
    t = np.arange(0, 30.0 + T / 2, T)
    poses = np.zeros((t.size, 6))
    poses[:, 1] = 6.0 * np.sin(2 * np.pi * t / 1.3)
    poses[:, 2] = 2.0 * t + 1.5 * np.cos(4 * np.pi * t / 1.3)
    write_recording(tmp_path / "rec.csv", t, poses)
    result = CliRunner().invoke(
        app, ["extrapolate", str(tmp_path / "rec.csv"), "-o", str(tmp_path / "o.csv"), "--json"]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["method"] == "teleweld"
    assert summary["axes"]["z"]["mode"] == "pattern"
    assert summary["axes"]["y"]["period_s"] == pytest.approx(1.3, rel=1e-4)
    assert 0.95 < summary["confidence"] <= 1.0


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("min_rhythm_confidence", 1.5, r"min_rhythm_confidence must be in \[0, 1\]"),
        ("velocity_window", 2, r"velocity_window must be in \[3, 1000\]"),
        ("rhythm_periods", 1, r"rhythm_periods must be in \[2, 1000\]"),
    ],
)
def test_new_parameters_are_checked(name, value, message):
    with pytest.raises(ValueError, match=message):
        ExtrapolationParams(**{name: value})
