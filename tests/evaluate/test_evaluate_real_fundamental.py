"""The fundamental, not a multiple: the full default method on real-like closed-form motion.

Each signal is built so that its repetition period is known exactly; the method must return
it (not half, not twice) through ``make_method("teleweld").fit``.
"""

import numpy as np
import pytest

from teleweld.extrapolation import (
    ExtrapolationParams,
    joint_fundamental_lag,
    make_method,
)

T = 0.004
N = 3750  # the 15 s fit window (ExtrapolationParams.fit_window_samples)


def _poses(y, z, travel_mm_s=4.0):
    k = np.arange(y.shape[0])
    poses = np.zeros((y.shape[0], 6))
    poses[:, 0] = 20.0
    poses[:, 1] = y
    poses[:, 2] = z + travel_mm_s * T * k
    return poses


def _fitted_period(poses, **params):
    model = make_method("teleweld", ExtrapolationParams(**params)).fit(poses)
    assert model.mode == "pattern"
    return model.summary()["axes"]["y"]["period_s"]


def _phase(period_s, n=N):
    return 2 * np.pi * np.arange(n) * T / period_s


def test_walk_like_motion_yields_the_stride_not_the_step():
    # y bounces every step (0.6 s, strong second harmonic of the stride), z sways only every
    # stride (1.2 s): the motion as a whole repeats every 1.2 s.
    rng = np.random.default_rng(1)
    stride = 1.2
    ph = _phase(stride)
    y = 6.0 * np.sin(2 * ph) + 1.0 * np.sin(4 * ph + 0.3) + 0.3 * rng.standard_normal(N)
    z = 3.0 * np.sin(ph + 0.5) + 0.3 * rng.standard_normal(N)
    period = _fitted_period(_poses(y, z))
    assert period == pytest.approx(stride, rel=0.01)


def test_alternate_repetitions_that_differ_slightly_keep_the_repetition_period():
    # Every other repetition is 8 % smaller: strictly the signal repeats every 2P, but the
    # person repeats every P, and P is what the continuation shows.
    rng = np.random.default_rng(2)
    rep = 0.9
    ph = _phase(rep)
    cycle = np.floor(ph / (2 * np.pi)).astype(int)
    gain = np.where(cycle % 2 == 0, 1.0, 0.92)
    y = 6.0 * gain * np.sin(ph) + 0.3 * rng.standard_normal(N)
    z = 1.5 * gain * np.sin(2 * ph) + 0.3 * rng.standard_normal(N)
    period = _fitted_period(_poses(y, z))
    assert period == pytest.approx(rep, rel=0.01)


@pytest.mark.parametrize("a2", [1.0, 2.0])
def test_strong_second_harmonic_does_not_halve_the_period(a2):
    rng = np.random.default_rng(3)
    p = 1.1
    ph = _phase(p)
    y = 4.0 * np.sin(ph) + 4.0 * a2 * np.sin(2 * ph + 0.7) + 0.3 * rng.standard_normal(N)
    z = 0.3 * rng.standard_normal(N)
    period = _fitted_period(_poses(y, z))
    assert period == pytest.approx(p, rel=0.01)


def test_joint_fundamental_lag_picks_the_shortest_multiple_that_repeats_nearly_best():
    k = np.arange(N)
    step = 150
    r = np.column_stack([np.sin(2 * np.pi * k / step), 0.8 * np.sin(np.pi * k / step)])
    assert joint_fundamental_lag(r, step, max_lag=1000) == pytest.approx(2 * step, abs=1)
    same = np.column_stack([np.sin(2 * np.pi * k / step), np.cos(2 * np.pi * k / step)])
    assert joint_fundamental_lag(same, step, max_lag=1000) == step
    # a multiple beyond max_lag is not considered
    assert joint_fundamental_lag(r, step, max_lag=200) == step


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"ratio": 0.0}, "ratio must be in"), ({"multiples": 0}, "multiples must be")],
)
def test_joint_fundamental_lag_checks_its_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        joint_fundamental_lag(np.ones((100, 2)), 10, max_lag=50, **kwargs)
