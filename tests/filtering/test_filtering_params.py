"""FilterParams validation, the filter interface and the run helper."""

import dataclasses

import numpy as np
import pytest

from teleweld.filtering import (
    FilterOutput,
    FilterParams,
    FilterStatus,
    FrameFilter,
    HoldLastFrame,
    LinearInterpolationLate,
    PoseFilter,
    run_filter,
)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("cycle_time_s", 0.0, r"cycle_time_s must be a finite number in \(0, 0.1\]"),
        ("cycle_time_s", float("nan"), "cycle_time_s"),
        ("frame_period_s", -0.02, "frame_period_s"),
        ("max_dropout_s", 0.0, "max_dropout_s"),
        ("bridging_after_s", 0.1, r"bridging_after_s must be .* \(0, 0.1\)"),
        ("process_noise_mm", 0.0, "process_noise_mm"),
        ("process_noise_deg", float("inf"), "process_noise_deg"),
        ("measurement_noise_mm", -1.0, "measurement_noise_mm"),
        ("measurement_noise_deg", 0.0, "measurement_noise_deg"),
        ("observer_frequency_hz", 70.0, r"observer_frequency_hz must be .* \(0, 62.5\]"),
        ("observer_damping", 0.0, "observer_damping"),
        ("initial_velocity_std", 0.0, "initial_velocity_std"),
        ("initial_acceleration_std", 0.0, "initial_acceleration_std"),
        ("initial_jerk_std", 0.0, "initial_jerk_std"),
        ("kalman_states", 5, "kalman_states must be 3 .* or 4"),
        ("init_frames", 0, r"init_frames must be an integer in \[1, 1000\]"),
        ("init_frames", 2.5, "init_frames"),
        ("wrap_angles", "yes", "wrap_angles must be True or False"),
    ],
)
def test_invalid_parameters_are_named(field, value, match):
    with pytest.raises(ValueError, match=match):
        FilterParams(**{field: value})


def test_defaults_and_frozen():
    p = FilterParams()
    assert p.cycle_time_s == 0.004 and p.max_dropout_s == 0.1
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.cycle_time_s = 0.002  # type: ignore[misc]


def test_every_filter_has_the_interface():
    for cls in (PoseFilter, HoldLastFrame, LinearInterpolationLate):
        f = cls()
        assert isinstance(f, FrameFilter)
        out = FilterOutput()
        assert f.step(0.0, out) is out
        assert out.status == FilterStatus.NOT_INITIALISED == "not_initialised"


def test_hold_last_frame_holds_each_frame():
    f = HoldLastFrame(FilterParams(init_frames=1))
    pose = np.array([1.0, 2, 3, 4, 5, 6])
    f.push_frame(0.0, pose)
    out = f.step(0.004)
    np.testing.assert_array_equal(out.position, pose)
    assert out.status == "ok"


def test_linear_interpolation_late_plays_the_last_segment():
    f = LinearInterpolationLate(FilterParams(init_frames=1))
    f.push_frame(0.00, np.zeros(6))
    f.push_frame(0.02, np.full(6, 2.0))
    # segment 0 -> 2 played from t = 0.02 over 0.02 s: half-way at 0.03
    np.testing.assert_allclose(f.step(0.03).position, 1.0)
    np.testing.assert_allclose(f.step(0.03 + 1e-3).velocity, 100.0)
    np.testing.assert_allclose(f.step(0.045).position, 2.0)  # then holds the newest frame


def test_run_filter_latency_delays_the_frames():
    # a constant that jumps: with latency L the output sees the jump L later
    ft = np.arange(0, 1, 0.02)
    fp = np.zeros((ft.size, 6))
    fp[ft >= 0.5, 0] = 1.0
    ct = np.arange(1, 250) * 0.004
    a = run_filter(HoldLastFrame(), ft, fp, ct)
    b = run_filter(HoldLastFrame(), ft, fp, ct, latency_s=0.012)
    assert ct[np.argmax(a.position[:, 0] > 0.5)] == pytest.approx(0.5, abs=1e-9)
    assert ct[np.argmax(b.position[:, 0] > 0.5)] == pytest.approx(0.512, abs=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"frame_poses": np.zeros((3, 5))}, r"frame_poses must have shape \(3, 6\)"),
        ({"cycle_t": np.array([0.0, 0.0])}, "strictly increasing"),
        ({"latency_s": -1.0}, "latency_s"),
        ({"filter": object()}, "push_frame"),
    ],
)
def test_run_filter_argument_errors(kwargs, match):
    args = {
        "filter": PoseFilter(),
        "frame_t": np.array([0.0, 0.02, 0.04]),
        "frame_poses": np.zeros((3, 6)),
        "cycle_t": np.array([0.004, 0.008]),
    } | kwargs
    with pytest.raises(ValueError, match=match):
        run_filter(**args)
