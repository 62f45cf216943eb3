"""PoseFilter and the baselines against closed-form signals and textbook oracles."""

import math

import numpy as np
import pytest
import scipy.linalg

from teleweld.filtering import (
    FilterOutput,
    FilterParams,
    FilterStatus,
    HoldLastFrame,
    LinearInterpolationLate,
    PoseFilter,
    lag_by_cross_correlation,
    observer_transition,
    peak_jerk,
    rms_error,
    run_filter,
)

FRAME = 0.02
CYCLE = 0.004
Y = 1  # the axis the test signals move


def sine_ramp(t):
    """1 Hz sine of 5 mm amplitude plus a 3 mm/s ramp."""
    return 5.0 * np.sin(2 * np.pi * t) + 3.0 * t


SINE_JERK = 5.0 * (2 * np.pi) ** 3  # peak |y'''| of sine_ramp, mm/s^3
SINE_ACC = 5.0 * (2 * np.pi) ** 2  # peak |y''|, mm/s^2
SINE_SPEED = 5.0 * 2 * np.pi + 3.0  # peak |y'|, mm/s


def sample(fn, duration, *, rng=None, jitter=0.0, noise=0.0, t0=0.01, axis=Y, base=None):
    """Camera frames of a closed-form signal: 50 Hz, uniform timing jitter, Gaussian noise."""
    n = np.arange(round(duration / FRAME))
    t = t0 + n * FRAME
    if jitter:
        t = t + rng.uniform(-jitter, jitter, n.size)
    poses = np.zeros((n.size, 6)) if base is None else np.tile(base, (n.size, 1))
    poses[:, axis] = fn(t)
    if noise:
        poses[:, axis] += rng.normal(0.0, noise, n.size)
    return t, poses


def cycles(duration):
    return np.arange(1, round(duration / CYCLE)) * CYCLE


def steady_state_gains(params, dt=FRAME):
    """Kalman gain and innovation std of the constant-acceleration model (scipy's DARE)."""
    q, r = params.process_noise_mm, params.measurement_noise_mm
    F = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
    Q = q * np.array(
        [
            [dt**5 / 20, dt**4 / 8, dt**3 / 6],
            [dt**4 / 8, dt**3 / 3, dt**2 / 2],
            [dt**3 / 6, dt**2 / 2, dt],
        ]
    )
    H = np.array([[1.0, 0.0, 0.0]])
    P = scipy.linalg.solve_discrete_are(F.T, H.T, Q, np.array([[r * r]]))
    S = P[0, 0] + r * r
    return (P @ H.T).ravel() / S, math.sqrt(S)


# -- quality against the baselines ---------------------------------------------------------
def test_beats_the_baselines_on_a_jittered_noisy_sine():
    rng = np.random.default_rng(20210077)
    ft, fp = sample(sine_ramp, 12.0, rng=rng, jitter=0.002, noise=0.1)
    ct = cycles(12.0)
    truth = sine_ramp(ct)
    keep = ct > 1.0  # after the start-up
    result = {}
    for name, f in [
        ("kalman", PoseFilter()),
        ("hold", HoldLastFrame()),
        ("late", LinearInterpolationLate()),
    ]:
        y = run_filter(f, ft, fp, ct).position[keep, Y]
        result[name] = (
            lag_by_cross_correlation(truth[keep], y, CYCLE, 0.1),
            rms_error(truth[keep], y),
            peak_jerk(y, CYCLE),
        )
    lag_k, rms_k, jerk_k = result["kalman"]
    lag_l, rms_l, _ = result["late"]
    _, _, jerk_h = result["hold"]
    # the one-frame-late interpolation lags by about one frame period (20 ms)
    assert 0.015 < lag_l < 0.025
    assert abs(lag_k) < 0.5 * abs(lag_l)
    assert rms_k < rms_l
    assert rms_k < 0.2  # mm, twice the camera noise
    assert jerk_k < jerk_h / 20


# -- exact tracking of polynomials ----------------------------------------------------------
def test_constant_is_held_exactly():
    base = np.array([120.0, -35.5, 110.25, 179.0, -12.5, 3.0])  # inside the gate box
    ft, fp = sample(lambda t: np.full_like(t, -35.5), 2.0, base=base)
    run = run_filter(PoseFilter(), ft, fp, cycles(2.0))
    seen = run.t >= ft[0]
    assert np.all(run.status[run.t > ft[2]] == FilterStatus.OK)
    np.testing.assert_array_equal(run.position[seen], np.broadcast_to(base, (seen.sum(), 6)))
    assert np.all(run.velocity[seen] == 0.0)
    assert np.all(run.acceleration[seen] == 0.0)


@pytest.mark.parametrize("states", [3, 4])
def test_ramp_is_tracked_with_zero_steady_state_error(states):
    rng = np.random.default_rng(5)
    ramp = lambda t: 2.0 + 15.0 * t  # noqa: E731  (mm, 15 mm/s)
    ft, fp = sample(ramp, 4.0, rng=rng, jitter=0.002)  # jittered but noiseless
    ct = cycles(4.0)
    run = run_filter(PoseFilter(FilterParams(kalman_states=states)), ft, fp, ct)
    late = ct > 3.0
    np.testing.assert_allclose(run.position[late, Y], ramp(ct[late]), atol=1e-6)
    np.testing.assert_allclose(run.velocity[late, Y], 15.0, atol=1e-5)
    np.testing.assert_allclose(run.acceleration[late, Y], 0.0, atol=1e-3)


def test_parabola_is_tracked_with_zero_steady_state_error():
    # the constant-acceleration model has no steady-state error for a parabola either
    para = lambda t: 1.0 - 4.0 * t + 6.0 * t**2  # noqa: E731
    ft, fp = sample(para, 4.0)
    ct = cycles(4.0)
    run = run_filter(PoseFilter(), ft, fp, ct)
    late = ct > 3.0
    np.testing.assert_allclose(run.position[late, Y], para(ct[late]), atol=1e-6)
    np.testing.assert_allclose(run.velocity[late, Y], -4.0 + 12.0 * ct[late], atol=1e-5)
    np.testing.assert_allclose(run.acceleration[late, Y], 12.0, atol=1e-3)


def test_constant_jerk_model_tracks_a_cubic():
    cubic = lambda t: 0.5 * t**3 - t  # noqa: E731
    ft, fp = sample(cubic, 4.0)
    ct = cycles(4.0)
    run = run_filter(PoseFilter(FilterParams(kalman_states=4)), ft, fp, ct)
    late = ct > 3.0
    np.testing.assert_allclose(run.position[late, Y], cubic(ct[late]), atol=1e-5)


# -- smoothness ---------------------------------------------------------------------------
def test_no_step_in_position_or_velocity_at_frame_arrivals():
    rng = np.random.default_rng(77)
    params = FilterParams()
    ft, fp = sample(sine_ramp, 10.0, rng=rng, jitter=0.002, noise=0.1)
    ct = cycles(10.0)
    keep = ct > 1.0
    # Bound on the output's acceleration: the signal's own plus what one Kalman correction
    # can demand of the PT-2 stage, (K_a + 2 zeta w K_v + w^2 K_p) |innovation|, with the
    # steady-state gains from scipy's Riccati solver and a 4-sigma innovation.
    K, sigma_innov = steady_state_gains(params)
    w = 2 * np.pi * params.observer_frequency_hz
    margin = (K[2] + 2 * params.observer_damping * w * K[1] + w * w * K[0]) * 4 * sigma_innov
    bound = SINE_ACC + margin
    for f, smooth in [
        (PoseFilter(params), True),
        (HoldLastFrame(params), False),
        (LinearInterpolationLate(params), False),
    ]:
        run = run_filter(f, ft, fp, ct)
        y = run.position[keep, Y]
        # per-cycle change of the finite-difference velocity, over dt: an acceleration
        worst = np.max(np.abs(np.diff(y, 2))) / CYCLE**2
        assert (worst <= bound) == smooth, (type(f).__name__, worst, bound)
    # the bound is meaningful: a 0.1 mm position step would break it (0.1/dt^2 = 6250 mm/s^2)
    assert bound < 0.1 / CYCLE**2


def test_reported_velocity_is_the_derivative_of_the_position():
    rng = np.random.default_rng(8)
    ft, fp = sample(sine_ramp, 6.0, rng=rng, jitter=0.002)
    run = run_filter(PoseFilter(), ft, fp, cycles(6.0))
    keep = run.t > 1.0
    y, v = run.position[keep, Y], run.velocity[keep, Y]
    # the position increment of each cycle is the integral of the velocity (trapezoid rule)
    # to 0.3 % of the peak speed
    trapezoid = 0.5 * (v[1:] + v[:-1])
    np.testing.assert_allclose(np.diff(y) / CYCLE, trapezoid, atol=0.003 * SINE_SPEED)


# -- dropouts and status ------------------------------------------------------------------
def _with_gap(ft, fp, after, length):
    """Drop the frames so that none arrives for ``length`` seconds after time ``after``."""
    drop = (ft > after + 1e-9) & (ft < after + length - 1e-9)
    return ft[~drop], fp[~drop]


def test_an_80ms_gap_is_bridged():
    ft, fp = sample(sine_ramp, 6.0)
    ft, fp = _with_gap(ft, fp, 2.99, 0.08)  # frames at 2.99 s and 3.07 s, none between
    last_before = ft[ft < 3.0][-1]
    first_after = ft[ft >= 3.0][0]
    assert first_after - last_before == pytest.approx(0.08)
    ct = cycles(6.0)
    run = run_filter(PoseFilter(), ft, fp, ct)
    gap = (ct > last_before) & (ct < first_after)
    assert set(run.status[gap]) == {"ok", "bridging"}
    age = ct - last_before
    np.testing.assert_array_equal(run.status[gap] == "bridging", age[gap] > 0.03)
    # Holding the last frame would miss up to the peak speed times the gap (2.7 mm here, the
    # gap is near the sine's zero crossing: peak speed and peak jerk). The prediction must
    # miss at most a quarter of that, and under 1 mm.
    tau = first_after - last_before
    err = np.abs(run.position[gap, Y] - sine_ramp(ct[gap]))
    assert err.max() < min(0.25 * SINE_SPEED * tau, 1.0)
    # and the frames after the gap bring it back to its accuracy before the gap
    before = (ct > 2.0) & (ct < last_before)
    after = ct > first_after + 0.5
    e_before = np.max(np.abs(run.position[before, Y] - sine_ramp(ct[before])))
    assert np.max(np.abs(run.position[after, Y] - sine_ramp(ct[after]))) < 1.2 * e_before + 0.01
    assert np.all(run.status[(ct > 1.0) & ~gap] == "ok")


def test_a_150ms_gap_goes_stale_and_recovers():
    ft, fp = sample(sine_ramp, 6.0)
    ft, fp = _with_gap(ft, fp, 2.99, 0.15)  # the next frame on the 50 Hz grid is at 3.15 s
    last_before = ft[ft < 3.0][-1]
    resumed = ft[ft >= 3.0][:3]
    assert resumed[0] - last_before > 0.15
    ct = cycles(6.0)
    params = FilterParams()
    f = PoseFilter(params)
    run = run_filter(f, ft, fp, ct)
    stale = (ct - last_before > params.max_dropout_s) & (ct < resumed[0])
    assert stale.any()
    assert np.all(run.status[stale] == "stale")
    assert np.all(run.status[(ct > last_before) & (ct - last_before <= 0.1)] != "stale")
    # stale: holds still, no extrapolation
    held = run.position[stale]
    np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))
    assert np.all(run.velocity[stale] == 0.0) and np.all(run.acceleration[stale] == 0.0)
    # re-initialised: not usable until init_frames frames, then ok again
    assert f.n_reinitialised == 2  # the first frame and the one after the gap
    warming = (ct >= resumed[0]) & (ct < resumed[params.init_frames - 1])
    assert np.all(run.status[warming] == "not_initialised")
    assert np.all(run.status[(ct >= resumed[-1]) & (ct < resumed[-1] + 0.01)] == "ok")
    # velocity leaves the hold continuously: the PT-2 stage can demand at most w^2 |e0|
    # (e0 = new frame - held position, zero velocity at the restart) plus the signal's own
    # acceleration and the velocity error 2 zeta w |v| it builds up (|v| <= the peak speed)
    first = np.argmax(ct >= resumed[0])
    w = 2 * np.pi * params.observer_frequency_hz
    e0 = abs(fp[np.argmax(ft >= resumed[0]), Y] - held[0, Y])
    dv = np.abs(np.diff(run.velocity[first - 1 : first + 100, Y]))
    assert dv.max() <= CYCLE * (w * w * e0 + 2 * w * SINE_SPEED + SINE_ACC) * 1.5
    assert abs(run.velocity[first, Y]) <= CYCLE * w * w * e0 * 1.01
    # and it converges back to its accuracy before the gap
    before = (ct > 2.0) & (ct < last_before)
    e_before = np.max(np.abs(run.position[before, Y] - sine_ramp(ct[before])))
    late = ct > resumed[0] + 0.6
    assert np.max(np.abs(run.position[late, Y] - sine_ramp(ct[late]))) < 1.2 * e_before + 0.01


def test_status_before_any_frame():
    f = PoseFilter()
    out = f.step(0.0)
    assert out.status == "not_initialised"
    assert np.all(out.position == 0.0) and math.isinf(out.frame_age_s)


# -- bad frames ---------------------------------------------------------------------------
def test_nonfinite_frames_are_rejected_and_counted():
    ft, fp = sample(sine_ramp, 3.0)
    fp[[10, 40, 41]] = np.nan
    fp[60, 3] = np.inf
    ft = ft.copy()
    ft[80] = np.nan
    f = PoseFilter()
    run = run_filter(f, ft, fp, cycles(3.0))
    assert f.n_rejected_nonfinite == 5
    assert f.n_accepted == ft.size - 5
    assert np.isfinite(run.position).all() and np.isfinite(run.velocity).all()
    assert np.isfinite(run.acceleration).all()
    assert f.push_frame(10.0, np.full(6, np.nan)) is False


def test_out_of_order_and_duplicate_frames_are_rejected_and_counted():
    ft, fp = sample(sine_ramp, 3.0)
    f, ref = PoseFilter(), PoseFilter()
    out, out_ref = FilterOutput(), FilterOutput()
    k = 0
    for t in cycles(3.0):
        while k < ft.size and ft[k] <= t:
            assert f.push_frame(ft[k], fp[k])
            ref.push_frame(ft[k], fp[k])
            if k in (20, 50):
                assert not f.push_frame(ft[k], fp[k] + 1.0)  # duplicate time
                assert not f.push_frame(ft[k] - 0.01, fp[k] + 1.0)  # older than the newest
            k += 1
        f.step(t, out)
        ref.step(t, out_ref)
        np.testing.assert_array_equal(out.position, out_ref.position)
    assert f.n_rejected_out_of_order == 4


def test_bad_arguments():
    f = PoseFilter()
    with pytest.raises(ValueError, match=r"pose must have shape \(6,\)"):
        f.push_frame(0.0, np.zeros(3))
    f.step(1.0)
    with pytest.raises(ValueError, match="t must be finite and after"):
        f.step(1.0)
    with pytest.raises(ValueError, match="params must be a FilterParams"):
        PoseFilter({"cycle_time_s": 0.004})


# -- angles -------------------------------------------------------------------------------
def test_angle_crossing_180_degrees_is_no_jump():
    c = lambda t: 170.0 + 20.0 * t  # noqa: E731  (deg, crosses 180 at t = 0.5 s)
    ft, fp = sample(lambda t: (c(t) + 180.0) % 360.0 - 180.0, 3.0, axis=5)
    ct = cycles(3.0)
    run = run_filter(PoseFilter(), ft, fp, ct)
    late = ct > 1.5
    np.testing.assert_allclose(run.position[late, 5], c(ct[late]), atol=1e-6)
    assert np.max(np.abs(np.diff(run.position[ct > 0.2, 5]))) < 0.2


# -- the observer's exact solution ----------------------------------------------------------
@pytest.mark.parametrize("zeta", [0.3, 0.9999999, 1.0, 1.0000002, 2.5])
@pytest.mark.parametrize("dt", [0.0, 0.004, 0.137])
def test_observer_transition_matches_expm(zeta, dt):
    w = 2 * np.pi * 7.0
    A = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    np.testing.assert_allclose(
        np.array(observer_transition(w, zeta, dt)).reshape(2, 2),
        scipy.linalg.expm(A * dt),
        rtol=1e-7,
        atol=1e-9,
    )


def test_extra_cycles_between_frames_do_not_change_the_trajectory():
    # the error ODE is solved exactly: stepping twice as often samples the same curve (to
    # rounding), so the output does not depend on the cycle time
    rng = np.random.default_rng(3)
    ft, fp = sample(sine_ramp, 2.0, rng=rng, noise=0.1, t0=0.0101)
    a, b = PoseFilter(), PoseFilter()
    k = 0
    for t in cycles(2.0):
        while k < ft.size and ft[k] <= t:
            a.push_frame(ft[k], fp[k])
            b.push_frame(ft[k], fp[k])
            k += 1
        if k:
            a.step(t - CYCLE / 2)  # an extra cycle half-way, with the same frames known
        out_a, out_b = a.step(t), b.step(t)
        np.testing.assert_allclose(out_a.position, out_b.position, rtol=0, atol=1e-9)
        np.testing.assert_allclose(out_a.velocity, out_b.velocity, rtol=0, atol=1e-7)
