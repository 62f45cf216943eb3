"""Parameters of the extrapolation, with the paper's Table 1 as defaults."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

__all__ = ["ExtrapolationParams"]


def sample_words(samples: float, sample_time: float | None) -> str:
    """``"3750 samples (15 s at 4 ms)"``: a number of samples and the seconds they cover.

    The seconds are ``samples × sample_time`` (so they always agree with the count); a
    fractional count (a period) keeps one decimal. Without a sample time: ``"3750 samples"``.
    """
    count = f"{samples:.0f}" if float(samples).is_integer() else f"{samples:.1f}"
    if sample_time is None:
        return f"{count} samples"
    return f"{count} samples ({samples * sample_time:.6g} s at {1e3 * sample_time:g} ms)"


def _check_range(
    name: str, value: float, low: float, high: float, *, low_open: bool = False
) -> None:
    ok = math.isfinite(value) and (value > low if low_open else value >= low) and value <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ValueError(f"{name} must be in {bracket}{low:g}, {high:g}], got {value!r}")


def _check_number_fields(params: Any, *, finite: bool = False) -> None:
    """Refuse a dataclass field of the wrong numeric type, naming the field and the value.

    An ``int`` field takes an int, any other field an int or a float; a bool is neither.

    Parameters
    ----------
    params : dataclass instance
        The settings checked (every field numeric, or a bool switch).
    finite : bool
        Also refuse NaN and ±inf (otherwise the range checks catch them).

    Raises
    ------
    ValueError
        ``"<field> must be an integer"``, ``"... a number"`` or ``"... finite"``.
    """
    for f in fields(params):
        value = getattr(params, f.name)
        if f.type in ("bool", bool):  # a switch, not a number
            if not isinstance(value, bool):
                raise ValueError(f"{f.name} must be true or false, got {value!r}")
            continue
        integer = f.type in ("int", int)
        if isinstance(value, bool) or not isinstance(value, int if integer else int | float):
            kind = "an integer" if integer else "a number"
            raise ValueError(f"{f.name} must be {kind}, got {value!r}")
        if finite and not math.isfinite(value):
            raise ValueError(f"{f.name} must be finite, got {value!r}")


@dataclass(frozen=True)
class ExtrapolationParams:
    """Parameters of the trajectory extrapolation.

    The defaults are the paper's Table 1, plus the fit window (15 s) and the tremor threshold
    (3.0 mm) from its Section 3.1, and the ACF probe spacing that the paper leaves open.

    Parameters
    ----------
    sample_time : float
        Sample time T in seconds (Table 1: 0.004 s, the robot's 4 ms cycle).
    support_points : int
        Number n of spline supporting points per period (Table 1: 10), Eq. (6)-(16).
    acf_horizon : int
        Largest ACF lag m in samples (Table 1: 2000, i.e. 8 s at 4 ms), Eq. (4).
    tremor_threshold_mm : float
        Residual RMS at or below which an axis is continued as a straight line (3.0 mm).
    fit_window_s : float
        Length of measured data before activation that the fit uses (15 s).
    blend_decay : float
        Decay τ per sample of the translational blending term, Eq. (20) (Table 1: 0.02).
    rotation_blend : float
        Rotational blending coefficient δ of the resumption, Eq. (21) (Table 1: 6.623e-3).
    orientation_error_max : float
        Orientation error threshold e_max in deg² that ends the resumption, Eq. (22) (0.2).
    probe_spacing : int
        Spacing s of the ACF probe lags in samples (not in the paper). The sampled search
        finds the same peak as an exhaustive one as long as the probe nearest the true peak
        (at most s/2 away) stays above the probes near the next multiple of the period, whose
        raw ACF is lower by the lost overlap, Ψ(2P)/Ψ(P) ≈ (N − 2P)/(N − P). For a sine this
        holds when 1 − cos(πs/P) < P/(N − P); with N = 3750 samples (15 s) the default,
        s = 10 samples (0.04 s), satisfies it for every period from 0.5 s up, at a cost of
        m/s = 200 dot products per axis (about 0.2 ms here).
    amplitude_periods : int
        Number of most recent periods whose per-period extremes set the amplitude, Eq. (17)-(18)
        (the paper: 3); the improved method fits its spline over the same periods.
    min_rhythm_confidence : float
        ``acf-spline`` method only: the normalised ACF at the period (how much of the motion
        repeats after one period) below which there is "no stable rhythm" and the method
        refuses rather than continue a wrong pattern.
    velocity_window : int
        ``acf-spline`` method only: samples before activation through which a parabola predicts
        the next step, for the velocity-continuous blend; 3 carries the last velocity on by
        the last acceleration exactly.
    velocity_blend_decay : float
        ``acf-spline`` method only: decay λ per sample of the velocity term of the blend (0.1:
        gone within about 0.2 s).
    max_velocity_blend_mm : float
        ``acf-spline`` method only: the largest excursion the velocity term may make, q/(λ·e).
    rhythm_periods : int
        ``acf-spline`` and the default: how many of the most recent whole periods are
        correlated with the earlier ones to refine the period. Fewer follow a welder whose
        cadence wanders (on the standard suite's drifting operator, 5 instead of all halves
        the gap to the period at activation), more average the tremor better.
    """

    sample_time: float = 0.004
    support_points: int = 10
    acf_horizon: int = 2000
    tremor_threshold_mm: float = 3.0
    fit_window_s: float = 15.0
    blend_decay: float = 0.02
    rotation_blend: float = 6.623e-3
    orientation_error_max: float = 0.2
    probe_spacing: int = 10
    amplitude_periods: int = 3
    min_rhythm_confidence: float = 0.3
    velocity_window: int = 3
    rhythm_periods: int = 5
    velocity_blend_decay: float = 0.1
    max_velocity_blend_mm: float = 0.5

    def __post_init__(self) -> None:
        _check_number_fields(self)
        _check_range("sample_time", self.sample_time, 0.0, 1.0, low_open=True)
        _check_range("support_points", self.support_points, 3, 1000)
        _check_range("acf_horizon", self.acf_horizon, 4, 10_000_000)
        _check_range("tremor_threshold_mm", self.tremor_threshold_mm, 0.0, 1000.0)
        _check_range("fit_window_s", self.fit_window_s, 0.0, 3600.0, low_open=True)
        _check_range("blend_decay", self.blend_decay, 0.0, 10.0, low_open=True)
        _check_range("rotation_blend", self.rotation_blend, 0.0, 1.0, low_open=True)
        _check_range("orientation_error_max", self.orientation_error_max, 0.0, 1e6, low_open=True)
        _check_range("probe_spacing", self.probe_spacing, 1, max(1, self.acf_horizon // 2))
        _check_range("amplitude_periods", self.amplitude_periods, 1, 100)
        _check_range("min_rhythm_confidence", self.min_rhythm_confidence, 0.0, 1.0)
        _check_range("velocity_window", self.velocity_window, 3, 1000)
        _check_range("rhythm_periods", self.rhythm_periods, 2, 1000)
        _check_range("velocity_blend_decay", self.velocity_blend_decay, 0.0, 10.0, low_open=True)
        _check_range("max_velocity_blend_mm", self.max_velocity_blend_mm, 0.0, 100.0)

    @property
    def fit_window_samples(self) -> int:
        """Number of samples in the fit window, the activation sample included.

        Decided once, here: round(fit_window_s / sample_time), so 15 s at 4 ms is 3,750
        samples, the 3,750 cycles of 4 ms that end with the activation sample (its first and
        last sample are 14.996 s apart). A recording of exactly 15 s at 250 Hz fills it.
        """
        return max(1, round(self.fit_window_s / self.sample_time))

    def window_words(self, samples: int | None = None) -> str:
        """``"3750 samples (15 s at 4 ms)"``: a sample count and the seconds it covers."""
        n = self.fit_window_samples if samples is None else samples
        return sample_words(n, self.sample_time)
