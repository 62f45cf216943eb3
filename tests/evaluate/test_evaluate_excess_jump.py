"""The excess velocity jump on cases with a known answer."""

import numpy as np
import pytest

from teleweld.evaluate import activation_jump, excess_velocity_jump

T = 0.004
OMEGA = 2 * np.pi * 10.0  # tremor-like 10 Hz


def _tremor(k):
    poses = np.zeros((k.size, 6))
    poses[:, 1] = 0.3 * np.cos(OMEGA * k * T)  # largest acceleration at k = 0
    return poses


def test_a_smooth_continuation_has_no_excess_but_a_one_sided_jump():
    k = np.arange(-100, 101)
    signal = _tremor(k)
    measured, output = signal[:101], signal[100:]
    # The one-sided metric charges the signal's own acceleration over a cycle, |a|·T ...
    _, one_sided = activation_jump(measured, output, T)
    assert one_sided == pytest.approx(0.3 * OMEGA**2 * T, rel=0.02)
    # ... the excess only what the last acceleration does not explain: here the snap·T².
    assert excess_velocity_jump(measured, output, T) <= 0.3 * OMEGA**4 * T**2 * 1.5


def test_a_known_velocity_step_is_measured():
    k = np.arange(-100, 101)
    signal = _tremor(k)
    measured, output = signal[:101], signal[100:].copy()
    output[:, 2] += 25.0 * np.arange(output.shape[0]) * T  # 25 mm/s more from k = 0 on
    assert excess_velocity_jump(measured, output, T) == pytest.approx(25.0, abs=0.1)


def test_too_short_inputs_are_rejected():
    with pytest.raises(ValueError, match="at least 3"):
        excess_velocity_jump(np.zeros((2, 6)), np.zeros((4, 6)), T)
    # One check serves both metrics: each asks for its own number of measured samples, and
    # both for two output samples and a positive sample time.
    activation_jump(np.zeros((2, 6)), np.zeros((2, 6)), T)  # enough for the one-sided jump
    with pytest.raises(ValueError, match="measured needs at least 2 samples"):
        activation_jump(np.zeros((1, 6)), np.zeros((4, 6)), T)
    with pytest.raises(ValueError, match="output at least 2, got 3 and 1"):
        excess_velocity_jump(np.zeros((3, 6)), np.zeros((1, 6)), T)
    with pytest.raises(ValueError, match="sample_time must be positive"):
        excess_velocity_jump(np.zeros((3, 6)), np.zeros((2, 6)), -T)
