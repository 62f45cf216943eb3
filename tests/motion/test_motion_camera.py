"""The camera model: frame rate, jitter, noise and drops against binomial / chi-square bounds."""

import math

import numpy as np
import pytest

from teleweld.motion import (
    CameraModel,
    OperatorModel,
    camera_frames,
    standard_pattern,
    synthesize_weld,
)


@pytest.fixture(scope="module")
def weld():
    return synthesize_weld(standard_pattern("christmas-tree"), OperatorModel(), 300.0, seed=1)


def run_lengths(mask):
    """Lengths of the runs of True in a boolean array."""
    padded = np.concatenate([[False], mask, [False]]).astype(int)
    edges = np.flatnonzero(np.diff(padded))
    return edges[1::2] - edges[::2]


def test_frame_rate_and_nominal_timestamps(weld):
    frames = camera_frames(weld, CameraModel(drop_probability=0.0, jitter_s=0.001), seed=2)
    assert frames.n_frames == 300 * 50 + 1
    assert len(frames.t) == frames.n_frames
    np.testing.assert_allclose(frames.t, np.arange(frames.n_frames) / 50.0, atol=1e-9)
    mean_rate = (frames.n_frames - 1) / (frames.capture_t[-1] - frames.capture_t[0])
    assert mean_rate == pytest.approx(50.0, rel=1e-3)


@pytest.mark.parametrize("jitter", [0.0005, 0.002])
def test_jitter_std_as_requested(weld, jitter):
    frames = camera_frames(weld, CameraModel(jitter_s=jitter, drop_probability=0.0), seed=3)
    offset = frames.capture_t - frames.t
    n = len(offset)
    # chi-square: the sample std has relative standard error 1/sqrt(2n) (~0.6 % here)
    assert np.std(offset) == pytest.approx(jitter, rel=5 / math.sqrt(2 * n))
    assert abs(np.mean(offset)) < 5 * jitter / math.sqrt(n)


@pytest.mark.parametrize("p", [0.02, 0.1, 0.3])
def test_independent_drops_binomial(weld, p):
    frames = camera_frames(weld, CameraModel(drop_probability=p), seed=4)
    n = frames.n_frames
    assert abs(frames.dropped_fraction - p) < 4 * math.sqrt(p * (1 - p) / n)
    dropped = np.ones(n, dtype=bool)
    dropped[frames.frame_index] = False
    # independent drops: mean run of drops is 1 / (1 - p)
    runs = run_lengths(dropped)
    se = math.sqrt(p) / (1 - p) / math.sqrt(len(runs))
    assert runs.mean() == pytest.approx(1 / (1 - p), abs=5 * se)


def test_burst_drops_keep_fraction_and_mean_burst(weld):
    p, burst = 0.1, 4.0
    frames = camera_frames(weld, CameraModel(drop_probability=p, burst_length=burst), seed=5)
    n = frames.n_frames
    dropped = np.ones(n, dtype=bool)
    dropped[frames.frame_index] = False
    # Markov chain: the variance of the fraction is inflated by (1 + rho) / (1 - rho)
    leave = 1 / burst
    enter = p * leave / (1 - p)
    rho = 1 - leave - enter
    sd = math.sqrt(p * (1 - p) / n * (1 + rho) / (1 - rho))
    assert abs(frames.dropped_fraction - p) < 4 * sd
    runs = run_lengths(dropped)
    se = math.sqrt(burst * (burst - 1)) / math.sqrt(len(runs))  # geometric run lengths
    assert runs.mean() == pytest.approx(burst, abs=5 * se)


def test_noise_std_as_requested(weld):
    camera = CameraModel(noise_mm=0.3, noise_deg=0.2, drop_probability=0.0)
    frames = camera_frames(weld, camera, seed=6)
    noise = frames.poses - frames.hand
    n = len(noise)
    expected = np.array([0.3] * 3 + [0.2] * 3)
    np.testing.assert_allclose(np.std(noise, axis=0), expected, rtol=5 / math.sqrt(2 * n))
    assert np.all(np.abs(np.mean(noise, axis=0)) < 5 * expected / math.sqrt(n))


def test_without_jitter_frames_are_the_weld_samples(weld):
    camera = CameraModel(jitter_s=0.0, noise_mm=0.0, noise_deg=0.0, drop_probability=0.0)
    frames = camera_frames(weld, camera, seed=0)
    every = round(0.02 / weld.sample_time)
    np.testing.assert_allclose(frames.poses, weld.poses[::every], atol=1e-9)
    np.testing.assert_allclose(frames.truth, weld.truth[::every], atol=1e-9)


def test_jittered_frames_show_the_hand_at_the_capture_time(weld):
    frames = camera_frames(weld, CameraModel(jitter_s=0.002, noise_mm=0.0), seed=7)
    for axis in range(6):
        linear = np.interp(frames.capture_t, weld.t, weld.poses[:, axis])
        np.testing.assert_allclose(frames.hand[:, axis], linear, atol=0.05)
        truth = np.interp(frames.capture_t, weld.t, weld.truth[:, axis])
        np.testing.assert_allclose(frames.truth[:, axis], truth, atol=0.01)


def test_camera_seeds(weld):
    camera = CameraModel(drop_probability=0.05)
    a = camera_frames(weld, camera, seed=9)
    b = camera_frames(weld, camera, seed=9)
    c = camera_frames(weld, camera, seed=10)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.frame_index, b.frame_index)
    assert not np.array_equal(a.frame_index, c.frame_index)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"jitter_s": 0.01}, "jitter_s"),
        ({"noise_mm": -1.0}, "noise_mm"),
        ({"drop_probability": 0.95}, "drop_probability"),
        ({"drop_probability": 0.5, "burst_length": 0.5}, "burst_length"),
    ],
)
def test_camera_rejects_bad_parameters(kwargs, name):
    with pytest.raises(ValueError, match=f"^{name} must"):
        CameraModel(**kwargs)


def test_camera_faster_than_the_weld_is_refused():
    slow = synthesize_weld(standard_pattern("zigzag"), OperatorModel(), 2.0, sample_time=0.02)
    with pytest.raises(ValueError, match=r"^camera.rate_hz must be at most half .*\(25 Hz\)"):
        camera_frames(slow, CameraModel(), seed=0)
