"""Pose gating in the input filter: magnitude and χ² innovation gates, re-initialisation, and
a state that no input can make non-finite.

Truths: scipy's χ² quantile and binomial distribution, the steady-state innovation variance
from scipy's discrete algebraic Riccati solver, frames drawn from the filter's own stochastic
model (for which the χ² test is exact), and the synthetic welder's ground truth.
"""

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

from teleweld.filtering import (
    FilterCounters,
    FilterOutput,
    FilterParams,
    FilterStatus,
    HoldLastFrame,
    LinearInterpolationLate,
    PoseFilter,
    RejectReason,
    run_filter,
)
from teleweld.motion import (
    CameraModel,
    OperatorModel,
    camera_frames,
    standard_pattern,
    synthesize_weld,
)

FRAME = 0.02
CENTRE = np.array([150.0, 0.0, 0.0, 0.0, 15.0, 0.0])


def steady_innovation_variance(params: FilterParams, dt: float = FRAME) -> float:
    """S = H P H^T + r^2 of the constant-acceleration model in steady state (scipy's DARE)."""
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
    return float(P[0, 0] + r * r)


def settled_filter(params: FilterParams, seconds: float = 3.0) -> tuple[PoseFilter, float]:
    """A filter fed a still, noise-free hand at exactly 50 Hz until its gains have settled."""
    f = PoseFilter(params)
    t = 0.0
    for _ in range(round(seconds / FRAME)):
        t += FRAME
        assert f.push_frame(t, CENTRE)
        f.step(t)
    return f, t


# -- the χ² threshold -----------------------------------------------------------------------
@pytest.mark.parametrize("p", [1e-6, 1e-3, 0.05, 0.5])
def test_threshold_is_scipys_chi2_quantile_with_six_degrees_of_freedom(p):
    f = PoseFilter(FilterParams(gate_false_reject_probability=p))
    assert f.gate_threshold == pytest.approx(scipy.stats.chi2.ppf(1.0 - p, 6), rel=1e-9)


def test_probability_zero_switches_the_innovation_gate_off():
    f, t = settled_filter(FilterParams(gate_false_reject_probability=0.0))
    assert f.gate_threshold == math.inf
    # 300 mm, still inside the magnitude gate
    assert f.push_frame(t + FRAME, CENTRE + np.array([0, 300.0, 0, 0, 0, 0]))


@pytest.mark.parametrize("model_error", [0.0, 1.0])
@pytest.mark.parametrize("p", [1e-6, 0.01])
def test_a_frame_k_sigma_off_is_refused_exactly_beyond_the_chi2_quantile(p, model_error):
    params = FilterParams(gate_false_reject_probability=p, gate_model_error_mm=model_error)
    sigma = math.sqrt(steady_innovation_variance(params) + model_error**2)
    k_limit = math.sqrt(scipy.stats.chi2.isf(p, 6))  # d^2 = k^2 for an offset on one axis
    for k, accepted in [(0.99 * k_limit, True), (1.01 * k_limit, False)]:
        f, t = settled_filter(params)
        assert f.push_frame(t + FRAME, CENTRE + np.array([0, k * sigma, 0, 0, 0, 0])) is accepted
        assert f.innovation_d2 == pytest.approx(k * k, rel=1e-6)
        assert f.counters.rejected_innovation == (0 if accepted else 1)


def test_offsets_on_several_axes_add_up_in_the_test():
    params = FilterParams(gate_model_error_mm=0.0, gate_model_error_deg=0.0)
    sigma = math.sqrt(steady_innovation_variance(params))  # the same for mm and deg here
    k_limit = math.sqrt(scipy.stats.chi2.isf(params.gate_false_reject_probability, 6))
    each = 0.45 * k_limit * sigma  # 0.45 k on one axis passes; on all six, d^2 = 1.2 k^2
    f, t = settled_filter(params)
    assert f.push_frame(t + FRAME, CENTRE + np.array([0, each, 0, 0, 0, 0]))
    f, t = settled_filter(params)
    assert not f.push_frame(t + FRAME, CENTRE + each)
    assert f.innovation_d2 == pytest.approx(6 * 0.45**2 * k_limit**2, rel=1e-6)


def _model_frames(rng, params, runs, n_frames, jitter):
    """Frames of hands that *are* the filter's model: white jerk of PSD q, noise r, per axis.

    ``runs`` independent hands, shape (runs, n_frames, 6), on one jittered time grid. The
    start state is drawn from the filter's own prior given the first frame (the position
    within r of it, velocity and acceleration from the initial stds), so the Kalman filter
    is exact from the first frame on: its innovations are independent N(0, S).
    """
    q, r = params.process_noise_mm, params.measurement_noise_mm
    dts = FRAME + rng.uniform(-jitter, jitter, n_frames)
    t = 0.5 + np.cumsum(dts)
    x = np.zeros((runs, 6, 3))
    x[:, :, 0] = CENTRE
    x[:, :, 1] = rng.normal(0.0, params.initial_velocity_std, (runs, 6))
    x[:, :, 2] = rng.normal(0.0, params.initial_acceleration_std, (runs, 6))
    frames = np.zeros((runs, n_frames, 6))
    frames[:, 0] = x[:, :, 0] + rng.normal(0.0, r, (runs, 6))
    for k in range(1, n_frames):
        dt = dts[k]
        F = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
        Q = q * np.array(
            [
                [dt**5 / 20, dt**4 / 8, dt**3 / 6],
                [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                [dt**3 / 6, dt**2 / 2, dt],
            ]
        )
        w = rng.standard_normal((runs, 6, 3)) @ np.linalg.cholesky(Q).T
        x = x @ F.T + w
        frames[:, k] = x[:, :, 0] + rng.normal(0.0, r, (runs, 6))
    return t, frames


def test_monte_carlo_false_reject_rate_matches_the_configured_probability():
    """The gate refuses a frame that follows the model with the configured probability.

    Exact for a frame whose predecessors were all accepted: up to then the gated filter is
    the plain Kalman filter, whose innovations are independent N(0, S), so each such test
    is a Bernoulli(p) trial whatever came before. (After a refusal the next test is not:
    the refused frame said the prediction was off, and it stays off -- which is why the
    gate widens with the time since the last accepted frame and re-initialises at last.)
    So every run scores its frames up to and including its first refusal.
    """
    p = 0.02
    params = FilterParams(
        process_noise_mm=1e4,
        process_noise_deg=1e4,
        measurement_noise_mm=0.2,
        measurement_noise_deg=0.2,
        initial_velocity_std=2.0,
        initial_acceleration_std=20.0,
        gate_false_reject_probability=p,
        gate_model_error_mm=0.0,
        gate_model_error_deg=0.0,
        gate_margin_mm=1e6,
        gate_angle_limit_deg=1e6,
        wrap_angles=False,
    )
    rng = np.random.default_rng(12)
    t, frames = _model_frames(rng, params, runs=400, n_frames=40, jitter=0.004)
    trials = refused = 0
    for run in frames:
        f = PoseFilter(params)
        f.push_frame(t[0], run[0])
        for k in range(1, t.size):
            trials += 1
            if not f.push_frame(t[k], run[k]):
                refused += 1
                break
    low, high = scipy.stats.binom.interval(1.0 - 1e-4, trials, p)
    assert trials > 5000
    assert low <= refused <= high, (refused, trials, low, high)


# -- re-initialisation after persistent rejects ---------------------------------------------
def test_a_relocated_hand_is_followed_after_gate_reinit_frames_rejects():
    params = FilterParams()
    n = params.gate_reinit_frames
    f, t = settled_filter(params)
    # the hand (or the tracker's origin) moved by 150 mm: further than the gate widens to
    # over gate_reinit_frames frames (the predicted variance grows with the time since the
    # last accepted frame, so a smaller move is taken back even sooner)
    moved = CENTRE + np.array([0, 120.0, -90.0, 0, 0, 0])
    out = FilterOutput()
    f.step(t + 0.004, out)
    results, positions, velocities = [], [out.position.copy()], [out.velocity.copy()]
    tc = t + 0.004
    for k in range(1, 60):
        results.append(f.push_frame(t + k * FRAME, moved))
        for _ in range(5):
            tc += 0.004
            f.step(tc, out)
            positions.append(out.position.copy())
            velocities.append(out.velocity.copy())
    assert results[:n] == [False] * n  # N refused ...
    assert all(results[n:])  # ... then it is followed
    c = f.counters
    assert (c.rejected_innovation, c.reinit_after_rejects, c.consecutive_rejects) == (n, 1, 0)
    assert out.status == FilterStatus.OK
    np.testing.assert_allclose(out.position, moved, atol=1e-3)
    # no jump: the PT-2 observer pulls the output over, with the peak speed the module
    # docstring gives for a critically damped 10 Hz stage, omega * d / e (0.23 m/s per
    # 10 mm), so at most that times one cycle per cycle
    omega = 2 * np.pi * params.observer_frequency_hz
    peak = omega * 150.0 / math.e
    steps = np.linalg.norm(np.diff(np.array(positions)[:, :3], axis=0), axis=1)
    assert steps.max() <= 1.05 * peak * 0.004
    assert np.linalg.norm(np.array(velocities)[:, :3], axis=1).max() <= 1.05 * peak


def test_a_single_outlier_never_reaches_the_state():
    f, t = settled_filter(FilterParams())
    before = (f._x.copy(), f._P.copy())
    assert not f.push_frame(t + FRAME, CENTRE + np.array([0, 10.0, 0, 0, 0, 0]))  # 10 mm glitch
    np.testing.assert_array_equal(f._x, before[0])
    np.testing.assert_array_equal(f._P, before[1])
    assert f.push_frame(t + 2 * FRAME, CENTRE)  # the next good frame is taken
    assert f.counters.consecutive_rejects == 0


# -- the magnitude gate ---------------------------------------------------------------------
@pytest.mark.parametrize("cls", [PoseFilter, HoldLastFrame])
def test_magnitude_gate_is_the_workspace_plus_the_margin(cls):
    params = FilterParams(gate_false_reject_probability=0.0)
    low = np.array(params.gate_low_mm) - params.gate_margin_mm
    high = np.array(params.gate_high_mm) + params.gate_margin_mm
    for axis in range(3):
        for edge, sign in ((low, -1.0), (high, 1.0)):
            inside, outside = CENTRE.copy(), CENTRE.copy()
            inside[axis] = edge[axis]
            outside[axis] = edge[axis] + sign * 1e-6
            f = cls(params)
            assert not f.push_frame(0.0, outside)
            assert f.push_frame(0.01, inside)
            assert f.counters.rejected_magnitude == 1
    for angle in (params.gate_angle_limit_deg, -params.gate_angle_limit_deg):
        f = cls(params)
        pose = CENTRE.copy()
        pose[3] = angle
        assert f.push_frame(0.0, pose)
        pose[4] = angle * (1 + 1e-9)
        assert not f.push_frame(0.02, pose)
    for absurd in (1e4, 1e30, 1e308, -1e308):
        f = cls(params)
        assert not f.push_frame(0.0, CENTRE + np.array([0, absurd, 0, 0, 0, 0]))
        assert f.counters.as_dict()["rejected"] == 1


def test_counters_are_in_every_output_and_add_up():
    f = PoseFilter()
    out = f.step(0.001)
    assert out.counters is f.counters
    frames = [
        (0.02, CENTRE),
        (0.04, CENTRE + np.array([0, 1e5, 0, 0, 0, 0])),  # magnitude
        (0.02, CENTRE),  # duplicate time
        (math.nan, CENTRE),
        (0.06, CENTRE + np.array([0, 0, 100.0, 0, 0, 0])),  # innovation (even for a fresh filter)
        (0.08, CENTRE),
        (1e9, CENTRE),  # future
    ]
    f.step(0.05)
    for t, pose in frames:
        f.push_frame(t, pose)
    expected = FilterCounters(
        accepted=2,
        rejected_nonfinite=1,
        rejected_out_of_order=1,
        rejected_future=1,
        rejected_magnitude=1,
        rejected_innovation=1,
        reinitialised=1,
    )
    assert f.counters == expected
    assert f.counters.rejected == 5
    assert f.step(0.1).counters.as_dict()["rejected_future"] == 1
    assert {r.value for r in RejectReason} == {
        k.removeprefix("rejected_") for k in expected.as_dict() if k.startswith("rejected_")
    }


def test_frames_stamped_before_the_first_cycle_far_in_its_future_do_not_freeze_the_filter():
    f = PoseFilter()
    assert f.push_frame(1e300, CENTRE)  # no cycle yet: nothing to compare with
    out = f.step(1.0)  # the newest frame is 1e300 s ahead: stale, hold
    assert out.status == FilterStatus.STALE
    assert f.push_frame(1.01, CENTRE)  # a real frame starts afresh
    assert f.counters.reinitialised == 2


# -- no input makes the state non-finite ----------------------------------------------------
HOSTILE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True),
    st.sampled_from(
        [1e308, -1e308, math.inf, -math.inf, math.nan, 5e-324, -5e-324, 2.2250738585072014e-308]
    ),
    st.floats(-400.0, 400.0),
)
OPS = st.lists(
    st.one_of(
        st.tuples(
            st.just("frame"),
            HOSTILE,
            st.lists(HOSTILE, min_size=6, max_size=6),
            st.booleans(),
        ),
        st.tuples(st.just("step"), HOSTILE, st.just([]), st.booleans()),
    ),
    max_size=40,
)


def _state_is_finite(f):
    if not isinstance(f, PoseFilter):
        return True  # the baselines' state is their last frames; their output is checked
    state = (f._x, f._P, f._y, f._yd, f._x_pred, f._P_pred, f._S)
    return all(np.isfinite(a).all() for a in state)


@pytest.mark.parametrize(
    ("cls", "params"),
    [
        (PoseFilter, FilterParams()),
        (PoseFilter, FilterParams(gate_false_reject_probability=0.0, gate_margin_mm=1e6)),
        (HoldLastFrame, FilterParams()),
        (LinearInterpolationLate, FilterParams()),
    ],
    ids=["default", "gates-open", "hold", "late"],
)
@settings(max_examples=300, deadline=None)
@given(ops=OPS)
def test_no_input_makes_the_filter_state_or_output_non_finite(cls, params, ops):
    f = cls(params)
    out = FilterOutput()
    last_step = -math.inf
    for kind, t, pose, near in ops:
        if kind == "frame":
            values = np.array(pose)
            if near:  # a plausible frame with one hostile value, so the state gets going
                values = CENTRE.copy()
                values[int(abs(t)) % 6 if math.isfinite(t) else 0] = pose[0]
                if math.isfinite(last_step) and math.isfinite(t):
                    t = last_step + abs(t) % 0.2
            f.push_frame(t, values)
        elif math.isfinite(t) and t > last_step:
            f.step(t, out)
            last_step = t
            assert np.isfinite(out.position).all()
            assert np.isfinite(out.velocity).all()
            assert np.isfinite(out.acceleration).all()
        else:
            with pytest.raises(ValueError, match="t must be finite"):
                f.step(t, out)
        assert _state_is_finite(f)


# -- the welder is not affected -------------------------------------------------------------
@pytest.mark.parametrize("pattern", ["line", "zigzag", "christmas-tree"])
def test_the_gates_pass_the_synthetic_welder_untouched(pattern):
    """Default gates against gates off on the synthetic welder: no frame refused, the same
    output to 1e-9 mm (so lag and error are those of the ungated filter, which the closed-form
    tests in test_filtering_pose_filter.py pin down)."""
    weld = synthesize_weld(standard_pattern(pattern), OperatorModel(), 20.0, seed=4)
    frames = camera_frames(weld, CameraModel(), seed=4)
    gated = PoseFilter()
    run = run_filter(gated, frames.t, frames.poses, weld.t)
    ungated = PoseFilter(FilterParams(gate_false_reject_probability=0.0, gate_margin_mm=1e6))
    free = run_filter(ungated, frames.t, frames.poses, weld.t)
    assert gated.counters.rejected == 0
    assert gated.counters == ungated.counters
    np.testing.assert_allclose(run.position, free.position, rtol=0, atol=1e-9)
    assert gated.innovation_d2 < gated.gate_threshold


def test_the_magnitude_gate_follows_a_configured_input_box():
    """A box raised by 400 mm: a frame at z = 540 mm is inside it (and the gate made for it),
    but beyond the default gate (148 + 200 mm margin)."""
    from teleweld.control import InputBox

    box = InputBox(center=(150.0, 0.0, 400.0))
    params = FilterParams().for_box(box.low, box.high)
    assert params.gate_low_mm == tuple(box.low) and params.gate_high_mm == tuple(box.high)
    frame = np.array([150.0, 0.0, 540.0, 0.0, 15.0, 0.0])
    assert PoseFilter(params).push_frame(0.02, frame)
    refusing = PoseFilter(FilterParams())
    assert not refusing.push_frame(0.02, frame)
    assert refusing.counters.rejected_magnitude == 1
