"""The operator model: tremor and wobble bands and RMS, drift, seeds, against scipy oracles."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.signal import periodogram, welch

from teleweld.motion import OperatorModel, band_limited_noise, standard_pattern, synthesize_weld

DT = 0.004
FS = 1 / DT
EXACT = OperatorModel.exact()


def band_fraction(signal, low, high):
    """Share of the Welch PSD (Hann, 4 s segments) between low and high."""
    freq, psd = welch(signal, fs=FS, nperseg=1000, axis=0)
    inside = (freq >= low) & (freq <= high)
    return psd[inside].sum(axis=0) / psd.sum(axis=0)


def test_exact_operator_performs_the_pattern_exactly():
    p = standard_pattern("christmas-tree", direction_deg=15.0)
    weld = synthesize_weld(p, EXACT, 20.0, seed=3)
    start = np.asarray(weld.start_pose)
    np.testing.assert_array_equal(weld.poses, weld.truth)
    np.testing.assert_allclose(weld.truth[:, 1:3], start[1:3] + p.evaluate(weld.t), atol=1e-9)
    np.testing.assert_allclose(
        weld.truth[:, [0, 3, 4, 5]], np.broadcast_to(start[[0, 3, 4, 5]], (len(weld.t), 4))
    )
    np.testing.assert_allclose(weld.period, 1.5)
    np.testing.assert_allclose(weld.width, 12.0)
    np.testing.assert_allclose(weld.phase, 2 * math.pi * weld.t / 1.5, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("rms", [0.1, 0.3])
def test_tremor_has_requested_rms_in_8_to_12_hz(seed, rms):
    op = dataclasses.replace(EXACT, tremor_rms_mm=rms)
    weld = synthesize_weld(standard_pattern("zigzag"), op, 30.0, seed=seed)
    tremor = weld.poses[:, :3] - weld.truth[:, :3]
    np.testing.assert_allclose(np.sqrt(np.mean(tremor**2, axis=0)), rms, rtol=0.05)
    assert np.all(band_fraction(tremor, 8.0, 12.0) >= 0.9)


@pytest.mark.parametrize("seed", [0, 5])
@pytest.mark.parametrize("rms", [1.0, 2.5])
def test_wobble_has_requested_rms_in_1_to_3_5_hz(seed, rms):
    op = dataclasses.replace(EXACT, wobble_rms_mm=rms)
    weld = synthesize_weld(standard_pattern("christmas-tree"), op, 40.0, seed=seed)
    wobble = weld.poses[:, :3] - weld.truth[:, :3]
    np.testing.assert_allclose(np.sqrt(np.mean(wobble**2, axis=0)), rms, rtol=0.05)
    assert np.all(band_fraction(wobble, 1.0, 3.5) >= 0.9)


def test_tremor_and_wobble_add_up_and_are_independent_streams():
    p = standard_pattern("crescent")
    both = synthesize_weld(
        p, dataclasses.replace(EXACT, tremor_rms_mm=0.2, wobble_rms_mm=2.0), 30.0
    )
    tremor = synthesize_weld(p, dataclasses.replace(EXACT, tremor_rms_mm=0.2), 30.0)
    wobble = synthesize_weld(p, dataclasses.replace(EXACT, wobble_rms_mm=2.0), 30.0)
    total = both.poses - both.truth
    np.testing.assert_allclose(
        total, (tremor.poses - tremor.truth) + (wobble.poses - wobble.truth), atol=1e-12
    )
    np.testing.assert_allclose(
        np.sqrt(np.mean(total[:, :3] ** 2, axis=0)), math.hypot(0.2, 2.0), rtol=0.05
    )


def test_angle_tremor_rms_and_band():
    op = dataclasses.replace(EXACT, angle_tremor_deg=0.3)
    weld = synthesize_weld(standard_pattern("line"), op, 30.0, seed=4)
    noise = weld.poses[:, 3:] - weld.truth[:, 3:]
    np.testing.assert_allclose(np.sqrt(np.mean(noise**2, axis=0)), 0.3, rtol=0.05)
    assert np.all(band_fraction(noise, 8.0, 12.0) >= 0.9)
    np.testing.assert_array_equal(weld.poses[:, :3], weld.truth[:, :3])


def test_x_and_angles_wander_slowly_around_the_start_pose():
    op = dataclasses.replace(EXACT, x_wander_mm=2.0, angle_wander_deg=1.5)
    weld = synthesize_weld(standard_pattern("zigzag"), op, 400.0, seed=8)
    start = np.asarray(weld.start_pose)
    wander = weld.truth[:, [0, 3, 4, 5]] - start[[0, 3, 4, 5]]
    np.testing.assert_allclose(np.sqrt(np.mean(wander**2, axis=0)), [2.0, 1.5, 1.5, 1.5], rtol=0.01)
    bandwidth = op.drift_bandwidth_hz
    freq, power = periodogram(wander, fs=FS, axis=0)
    assert np.all(power[freq > 1.01 * bandwidth].sum(axis=0) < 1e-12 * power.sum(axis=0))
    # Bernstein's inequality for a signal band-limited to B: |dx/dt| <= 2 pi B max|x|
    rate = np.abs(np.diff(wander, axis=0)).max(axis=0) / DT
    assert np.all(rate <= 2 * math.pi * bandwidth * np.abs(wander).max(axis=0))


def test_drift_wanders_but_the_motion_stays_continuous():
    p = standard_pattern("christmas-tree")
    op = dataclasses.replace(
        EXACT,
        period_drift=0.1,
        width_drift=0.1,
        direction_drift_deg=5.0,
        speed_drift=0.1,
        drift_bandwidth_hz=0.2,
    )
    weld = synthesize_weld(p, op, 60.0, seed=11)
    assert np.ptp(weld.period) > 0.1 * p.period_s
    assert np.ptp(weld.width) > 0.1 * p.width_mm
    assert np.ptp(weld.direction_deg) > 2.0
    # the phase is the integral of the instantaneous frequency (trapezoidal rule)
    np.testing.assert_allclose(
        np.diff(weld.phase) / (2 * math.pi),
        0.5 * (1 / weld.period[1:] + 1 / weld.period[:-1]) * DT,
        rtol=1e-9,
    )
    # no jump: each step is within the fastest the drifted figure can move in one sample
    theta = np.linspace(0.0, 2 * math.pi, 100_001)
    figure = p.position(theta)
    figure_speed_per_rad = np.abs(np.diff(figure, axis=0)).max(axis=0).max() / (theta[1] - theta[0])
    omega = 2 * math.pi / weld.period
    bound = (
        (weld.width / p.width_mm * omega).max() * figure_speed_per_rad * math.sqrt(2)
        + weld.travel_speed.max()
    ) * DT
    steps = np.linalg.norm(np.diff(weld.truth[:, 1:3], axis=0), axis=1)
    assert steps.max() <= 1.05 * bound
    # and no kink: the second difference stays at acceleration scale, far from a step's
    assert np.abs(np.diff(weld.truth[:, 1:3], 2, axis=0)).max() < 0.05 * steps.max()


def test_width_drift_shows_in_each_period_peak_to_peak():
    p = standard_pattern("zigzag")
    op = dataclasses.replace(EXACT, width_drift=0.2, drift_bandwidth_hz=0.1)
    weld = synthesize_weld(p, op, 60.0, seed=2)
    k = round(p.period_s / DT)
    for start in range(0, len(weld.t) - k, k):
        window = slice(start, start + k)
        measured = np.ptp(weld.truth[window, 1])
        assert measured == pytest.approx(weld.width[window].mean(), rel=0.02)


def test_same_seed_same_output_other_seed_other_output():
    p, op = standard_pattern("circle"), OperatorModel()
    a = synthesize_weld(p, op, 10.0, seed=42)
    b = synthesize_weld(p, op, 10.0, seed=42)
    c = synthesize_weld(p, op, 10.0, seed=43)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.truth, b.truth)
    assert not np.allclose(a.poses, c.poses)
    assert not np.allclose(a.period, c.period)


def test_sample_grid():
    weld = synthesize_weld(standard_pattern("zigzag"), OperatorModel(), 2.0, sample_time=0.004)
    assert len(weld.t) == 501
    np.testing.assert_allclose(np.diff(weld.t), 0.004)
    assert weld.duration == pytest.approx(2.0)


def test_band_limited_noise_against_periodogram():
    rng = np.random.default_rng(0)
    noise = band_limited_noise(rng, 20_000, DT, (8.0, 12.0), 0.25, columns=2)
    assert noise.shape == (20_000, 2)
    np.testing.assert_allclose(np.sqrt(np.mean(noise**2, axis=0)), 0.25, rtol=1e-12)
    freq, power = periodogram(noise, fs=FS, axis=0)
    inside = (freq >= 8.0) & (freq <= 12.0)
    np.testing.assert_allclose(power[inside].sum(axis=0) / power.sum(axis=0), 1.0, rtol=1e-9)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("tremor_rms_mm", -0.1),
        ("wobble_rms_mm", math.nan),
        ("period_drift", 0.9),
        ("direction_drift_deg", -1.0),
        ("drift_bandwidth_hz", 0.0),
        ("tremor_band_hz", (12.0, 8.0)),
        ("wobble_band_hz", (0.0, 3.5)),
    ],
)
def test_operator_rejects_bad_parameters(field, value):
    with pytest.raises(ValueError, match=f"^{field} must"):
        OperatorModel(**{field: value})


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"duration_s": -1.0}, "duration_s"),
        ({"duration_s": 0.0}, "duration_s"),
        ({"sample_time": 0.0}, "sample_time"),
        ({"seed": -3}, "seed"),
        ({"start_pose": (0.0, 1.0)}, "start_pose"),
    ],
)
def test_synthesize_rejects_bad_arguments(kwargs, name):
    args = {"duration_s": 5.0, **kwargs}
    duration = args.pop("duration_s")
    with pytest.raises(ValueError, match=f"^{name} must"):
        synthesize_weld(standard_pattern("zigzag"), OperatorModel(), duration, **args)


def test_band_limited_noise_rejects_band_above_nyquist():
    with pytest.raises(ValueError, match=r"^band_hz must satisfy .*125 Hz"):
        band_limited_noise(np.random.default_rng(0), 100, DT, (100.0, 200.0), 1.0)
