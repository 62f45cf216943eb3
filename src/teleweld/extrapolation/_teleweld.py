"""The default method (``"teleweld"``): period and shape chosen by how well they predict.

The paper picks the period as the highest peak of the ACF and continues a spline of n = 10
points through the last period. On real human motion the highest peak is often a multiple,
a divisor or a tremor lag, and ten supports are too many for a sinusoid under heavy wobble
and too few for nothing else. Here every candidate is judged by what the extrapolation is
for, continuing the motion into time it has not seen:

1. the line-or-pattern decision on the joint y-z residual (:class:`JointDecision`);
2. candidate periods, all inside a plausible weave range ``[min_period_s, max_period_s]``
   (:class:`TeleweldParams`): the highest peaks of the overlap-normalised ACF of the joint
   residual, the multiples and divisors of the highest, and the peak of the spectrum, each
   refined below one sample (:func:`refine_period`), :func:`period_candidates`;
3. for each candidate period P and each shape complexity H (harmonics of a Fourier series,
   H = 0 is the line alone), time-series cross-validation: the line and the shape fitted by
   least squares on the earlier part of the window, scored on the ``holdout_s`` after it,
   twice (:func:`cross_validate`); the simplest model within ``tolerance`` of the best
   error wins (:func:`choose_pattern`);
4. refusal only when no model predicts: the chosen one's *predicted share*,
   1 − (its prediction error / the line's)², the share of the weave it predicts, below
   ``min_predicted_share``; the summary's ``confidence`` is that share;
5. the line and H harmonics fitted on the whole window, the latest periods weighted most
   (:class:`HarmonicLeastSquares`);
6. a C2 transition from the measured state onto the model (:class:`C2Blend`,
   :mod:`teleweld.extrapolation._transition`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_triangular

from teleweld.extrapolation._acf import PeriodEstimate, acf_fft, refine_period
from teleweld.extrapolation._errors import NoPatternError
from teleweld.extrapolation._harmonic import HarmonicShape, line_harmonic_design
from teleweld.extrapolation._improved import JointDecision, NoAmplitudeCorrection
from teleweld.extrapolation._linear import LinearFit
from teleweld.extrapolation._method import Extrapolator
from teleweld.extrapolation._model import AXES, AxisExtrapolation
from teleweld.extrapolation._params import ExtrapolationParams, _check_number_fields
from teleweld.extrapolation._transition import (
    QuinticBlend,
    hand_step_bound,
    quintic_onto,
    step_bounds,
)

__all__ = [
    "C2Blend",
    "CrossValidatedPattern",
    "HarmonicLeastSquares",
    "PatternChoice",
    "TeleweldParams",
    "choose_pattern",
    "cross_validate",
    "period_candidates",
    "teleweld_method",
]


@dataclass(frozen=True)
class TeleweldParams:
    """Settings of the default method beyond :class:`ExtrapolationParams`.

    Parameters
    ----------
    min_period_s, max_period_s : float
        The plausible weave periods (s): no period outside them is returned or continued.
        0.25 s (4 Hz, faster than a welder weaves) to 6 s (slower than a weave; a longer
        "period" in a 15 s window has fewer than 3 repetitions to confirm it).
    max_harmonics : int
        Largest shape complexity H tried.
    max_harmonic_hz : float
        No harmonic above this frequency (tremor, not shape).
    holdout_s : float
        Length of each cross-validation test part (s).
    folds : int
        Number of test parts (the last ``folds`` × ``holdout_s`` of the window, in turn).
    tolerance : float
        The fewest harmonics whose summed squared prediction error is within this fraction
        of the best one's (for the chosen period), plus ``standard_errors``, are chosen.
    standard_errors : float
        How many standard errors of the difference (over the test blocks) a simpler shape
        may predict worse and still be chosen (the one-standard-error rule).
    block_s : float
        Length of the test blocks whose errors give that standard error (s).
    period_tolerance : float
        A divisor of the best period whose prediction error is within this fraction of the
        weave's (the line's error) of the best period's is chosen: the fundamental, not a
        multiple.
    min_predicted_share : float
        Refuse below this cross-validated share of the weave predicted.
    decimation : int
        Every how many samples the cross-validation fits use (the final fit uses all).
    recent_half_life_s : float
        Half-life of the weights of the final fit (s), counted back from activation.
    state_window : int
        Longest parabola window for the velocity and acceleration at the press (the one that
        predicts the hand best is used, :func:`state_window_for`).
    transition_min_s, transition_max_s : float
        Range of durations of the C2 transition at activation (s).
    """

    min_period_s: float = 0.25
    max_period_s: float = 6.0
    max_harmonics: int = 12
    max_harmonic_hz: float = 12.0
    holdout_s: float = 2.5
    folds: int = 2
    tolerance: float = 0.01
    standard_errors: float = 0.0
    block_s: float = 0.5
    period_tolerance: float = 0.1
    min_predicted_share: float = 0.25
    decimation: int = 2
    recent_half_life_s: float = 5.0
    state_window: int = 31
    transition_min_s: float = 0.1
    transition_max_s: float = 2.0

    def __post_init__(self) -> None:
        _check_number_fields(self, finite=True)
        if not 0 < self.min_period_s < self.max_period_s:
            raise ValueError(
                f"need 0 < min_period_s < max_period_s, got {self.min_period_s!r}, "
                f"{self.max_period_s!r}"
            )
        for name, low in (("max_harmonics", 1), ("folds", 1), ("decimation", 1)):
            if getattr(self, name) < low:
                raise ValueError(f"{name} must be >= {low}, got {getattr(self, name)!r}")
        if self.state_window < 3:
            raise ValueError(f"state_window must be >= 3, got {self.state_window!r}")
        for name in (
            "max_harmonic_hz",
            "holdout_s",
            "transition_min_s",
            "recent_half_life_s",
            "block_s",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("tolerance", "period_tolerance", "min_predicted_share"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"{name} must be in [0, 1), got {getattr(self, name)!r}")
        if not self.transition_max_s >= self.transition_min_s:
            raise ValueError(
                f"transition_max_s must be >= transition_min_s, got {self.transition_max_s!r}"
            )


@dataclass(frozen=True)
class PatternChoice(PeriodEstimate):
    """The chosen period and shape complexity, with their cross-validated errors.

    Attributes
    ----------
    harmonics : int
        H of the chosen shape.
    predicted_share : float
        1 − SSE(model)/SSE(line) on the held-out parts, clipped to [0, 1].
    prediction_rms_mm : float
        RMS distance (y-z) between the chosen model's prediction and the held-out motion.
    weave_rms_mm : float
        The same for the line alone: how much motion there is to predict.
    scores : tuple of (period_s, harmonics, sse)
        Every candidate tried.
    half_life_s : float
        Half-life of the final fit's weights (s; inf: uniform), the one that predicted better.
    """

    harmonics: int = 0
    predicted_share: float = 0.0
    prediction_rms_mm: float = math.nan
    weave_rms_mm: float = math.nan
    scores: tuple[tuple[float, int, float], ...] = field(default=())
    half_life_s: float = math.inf

    @property
    def confidence(self) -> float:
        """The cross-validated share of the motion predicted."""
        return self.predicted_share


def _lag_range(n: int, sample_time: float, settings: TeleweldParams) -> tuple[int, int]:
    holdout = round(settings.holdout_s / sample_time)
    shortest_train = n - settings.folds * holdout
    low = math.ceil(settings.min_period_s / sample_time)
    high = min(math.floor(settings.max_period_s / sample_time), math.floor(shortest_train / 1.5))
    return low, high


def period_candidates(
    joint: np.ndarray, sample_time: float, settings: TeleweldParams, rhythm_periods: int = 5
) -> list[float]:
    """Candidate periods (samples) of a joint residual, all in the plausible range.

    Parameters
    ----------
    joint : ndarray, shape (N, m)
        The residual of every pattern axis.
    sample_time : float
        T (s).
    settings : TeleweldParams
        The plausible range and the cross-validation layout (which bounds the longest).
    rhythm_periods : int
        Periods :func:`refine_period` correlates (the most recent).

    Returns
    -------
    list of float
        Distinct candidates (1 % apart), each in [min_period_s, max_period_s] / T.

    Raises
    ------
    NoPatternError
        If the window is too short for any plausible period.
    """
    n = joint.shape[0]
    low, high = _lag_range(n, sample_time, settings)
    if high < low + 2:
        raise NoPatternError(
            f"a fit window of {n} samples ({n * sample_time:g} s) is too short to confirm any "
            f"period between {settings.min_period_s:g} s and {settings.max_period_s:g} s"
        )
    psi = sum(acf_fft(joint[:, c], high + 1) for c in range(joint.shape[1]))
    lags = np.arange(high + 2)
    normalised = psi / np.maximum(psi[0], 1e-300) * n / (n - lags)
    inner = normalised[low : high + 1]
    peaks = [
        low + i
        for i in range(1, inner.size - 1)
        if inner[i] >= inner[i - 1] and inner[i] > inner[i + 1]
    ]
    peaks.sort(key=lambda lag: -normalised[lag])
    raw: list[float] = [float(p) for p in peaks[:3]]
    if raw:
        top = raw[0]
        raw += [top * 2, top * 3, top / 2, top / 3]
    power = sum(
        np.abs(np.fft.rfft(joint[:, c] - joint[:, c].mean(), 8 * n)) ** 2
        for c in range(joint.shape[1])
    )
    freq = np.fft.rfftfreq(8 * n)
    band = (freq >= 1.0 / high) & (freq <= 1.0 / low)
    if np.any(band):
        raw.append(1.0 / float(freq[band][np.argmax(power[band])]))
    coarse: list[float] = []
    for lag in raw:
        if low <= lag <= high and all(abs(lag - other) > 0.03 * other for other in coarse):
            coarse.append(float(lag))
    out: list[float] = []
    for lag in coarse:
        # Two refinements, judged later by prediction: the latest rhythm (the ACF over the
        # most recent whole periods) and the whole window's (least squares over all of it).
        found = [_refined_by_fit(joint, lag, sample_time, settings)]
        try:
            found.append(refine_period(joint, lag, max_periods=rhythm_periods)[0])
        except NoPatternError:
            pass
        for refined in found:
            if not (low <= refined <= high and abs(refined - lag) <= 0.1 * lag):
                refined = lag
            if all(abs(refined - other) > 0.002 * other for other in out):
                out.append(float(refined))
    return out


def _fit_sse(joint: np.ndarray, lag: float, harmonics: int, step: int) -> float:
    """In-sample squared error of the line and ``harmonics`` of period ``lag`` (every step-th)."""
    n = joint.shape[0]
    index = np.arange(n - 1, -1, -step)
    design = line_harmonic_design(index - (n - 1.0), lag, harmonics)
    design[:, 1] /= n
    coef = np.linalg.solve(design.T @ design, design.T @ joint[index])
    return float(np.sum((joint[index] - design @ coef) ** 2))


def _refined_by_fit(
    joint: np.ndarray, lag: float, sample_time: float, settings: TeleweldParams
) -> float:
    """The period near ``lag`` that the whole window fits best (nonlinear least squares).

    Two parabolic steps on the in-sample error of the line and a few harmonics, at ±1 % and
    ±0.25 %: for one sinusoid in white noise, the periodogram's peak (maximum likelihood).
    """
    harmonics = max(1, min(3, math.floor(settings.max_harmonic_hz * lag * sample_time)))
    for delta in (0.01, 0.0025):
        lags = lag * np.array([1.0 - delta, 1.0, 1.0 + delta])
        e = [_fit_sse(joint, x, harmonics, 2 * settings.decimation) for x in lags]
        curvature = e[0] - 2.0 * e[1] + e[2]
        if curvature > 0:
            lag = float(lags[1] + 0.5 * delta * lag * (e[0] - e[2]) / curvature)
            lag = min(max(lag, lags[0]), lags[2])
        else:
            lag = float(lags[int(np.argmin(e))])
    return lag


def cross_validate(
    y: np.ndarray, lag: float, harmonics: int, sample_time: float, settings: TeleweldParams
) -> np.ndarray:
    """Squared prediction errors of the line with h = 0 … H harmonics of period ``lag``.

    The window's last ``folds`` × ``holdout_s`` are held out in turn: the model is fitted by
    least squares on everything before a test part (every ``decimation``-th sample) and
    continued over it. One Gram matrix per fold serves every h (nested designs, see
    :func:`line_harmonic_design`: the model with h harmonics solves its leading block). The
    errors are summed over the axes and over blocks of ``block_s`` of each test part, so that
    their spread gives the uncertainty of the comparison (:func:`choose_pattern`).

    Parameters
    ----------
    y : ndarray, shape (N, m)
        The measured positions of the pattern axes (line not removed).
    lag : float
        Period (samples).
    harmonics : int
        H, the most harmonics tried.
    sample_time : float
        T (s).
    settings : TeleweldParams
        Layout of the folds.

    Returns
    -------
    ndarray, shape (H + 1, B)
        SSE (mm²) of each of the B blocks, for h = 0 … H; ``.sum(axis=1)`` is the total.
    """
    n = y.shape[0]
    holdout = round(settings.holdout_s / sample_time)
    q = settings.decimation
    per_block = max(1, round(settings.block_s / (sample_time * q)))
    blocks: list[np.ndarray] = []
    scale = np.ones(2 + 2 * harmonics)
    scale[1] = 1.0 / n  # k in units of the window keeps the normal equations well scaled
    for fold in range(1, settings.folds + 1):
        start = n - fold * holdout
        train = np.arange(start % q, start, q)
        test = np.arange(start, start + holdout, q)
        design = line_harmonic_design(train - (n - 1), lag, harmonics) * scale
        ahead = line_harmonic_design(test - (n - 1), lag, harmonics) * scale
        gram, moment = design.T @ design, design.T @ y[train]
        errors = np.empty((harmonics + 1, test.size))
        for h in range(harmonics + 1):
            c = 2 + 2 * h
            coef = np.linalg.solve(gram[:c, :c], moment[:c])
            errors[h] = np.sum((y[test] - ahead[:, :c] @ coef) ** 2, axis=1)
        edges = np.arange(0, test.size, per_block)
        blocks.append(np.add.reduceat(errors, edges, axis=1))
    return np.concatenate(blocks, axis=1)


def choose_pattern(
    y: np.ndarray,
    joint: np.ndarray,
    params: ExtrapolationParams,
    settings: TeleweldParams,
) -> PatternChoice:
    """The period and shape complexity that predict the held-out motion best, simplest first.

    Parameters
    ----------
    y : ndarray, shape (N, m)
        Measured positions of the pattern axes.
    joint : ndarray, shape (N, m)
        Their residual from the line (for the candidates).
    params : ExtrapolationParams
        Sample time, ``rhythm_periods``.
    settings : TeleweldParams
        The search.

    Returns
    -------
    PatternChoice

    Raises
    ------
    NoPatternError
        If no candidate predicts ``min_predicted_share`` of the weave, in a welder's words.
    """
    T = params.sample_time
    candidates = period_candidates(joint, T, settings, params.rhythm_periods)
    scores: list[tuple[float, int, float]] = []
    blocks: dict[float, np.ndarray] = {}
    line_sse = math.nan

    def score(lag: float) -> None:
        nonlocal line_sse
        top = max(1, min(settings.max_harmonics, math.floor(settings.max_harmonic_hz * lag * T)))
        blocks[lag] = cross_validate(y, lag, top, T, settings)
        sse = blocks[lag].sum(axis=1)
        line_sse = float(sse[0])
        scores.extend((lag, h, float(sse[h])) for h in range(1, top + 1))

    for lag in candidates:
        score(lag)
    if scores:
        # The divisors of the best period are candidates too (refined on the whole window):
        # a multiple of the fundamental may have won only because its refinement was better.
        best = min(scores, key=lambda e: e[2])[0]
        low, high = _lag_range(y.shape[0], T, settings)
        for m in (2, 3, 4):
            lag = _refined_by_fit(joint, best / m, T, settings)
            if low <= lag <= high and all(abs(lag - c) > 0.002 * c for c in candidates):
                candidates.append(lag)
                score(lag)
    seconds = y.shape[0] * T
    if not scores:
        raise NoPatternError(
            f"the last {seconds:g} s have no steady rhythm: no repetition between "
            f"{settings.min_period_s:g} s and {settings.max_period_s:g} s"
        )
    lag, harmonics, sse = _simplest(scores, blocks, line_sse, settings)
    tested = settings.folds * math.ceil(round(settings.holdout_s / T) / settings.decimation)
    share = min(1.0, max(0.0, 1.0 - sse / line_sse)) if line_sse > 0 else 0.0
    prediction_rms, weave_rms = math.sqrt(sse / tested), math.sqrt(line_sse / tested)
    if share < settings.min_predicted_share:
        raise NoPatternError(
            f"the last {seconds:g} s have no steady rhythm: the best repeating pattern "
            f"(every {lag * T:.2f} s) predicts only {100 * share:.0f} % of the motion "
            f"(it misses by {prediction_rms:.1f} mm RMS over the next {settings.holdout_s:g} s "
            f"of a {weave_rms:.1f} mm weave; {100 * settings.min_predicted_share:.0f} % needed)"
        )
    half_life = _weighting(y, lag, harmonics, T, settings)
    return PatternChoice(
        lag=lag,
        sample_time=T,
        peak_ratio=share,
        harmonics=harmonics,
        predicted_share=share,
        prediction_rms_mm=prediction_rms,
        weave_rms_mm=weave_rms,
        scores=tuple((lg * T, h, s) for lg, h, s in scores),
        half_life_s=half_life,
    )


def _weighting(
    y: np.ndarray, lag: float, harmonics: int, sample_time: float, settings: TeleweldParams
) -> float:
    """The final fit's half-life: ``recent_half_life_s`` or none (inf), whichever predicts.

    The chosen model is fitted on each fold's training part both ways (weights halving every
    half-life back from the fold's end, or uniform) and scored on its test part.
    """
    n = y.shape[0]
    holdout = round(settings.holdout_s / sample_time)
    q = settings.decimation
    errors = {}
    for half_life in (settings.recent_half_life_s, math.inf):
        total = 0.0
        for fold in range(1, settings.folds + 1):
            start = n - fold * holdout
            train = np.arange(start % q, start, q)
            test = np.arange(start, start + holdout, q)
            root = np.exp2((train - (start - 1)) * sample_time / (2.0 * half_life))
            design = line_harmonic_design(train - (n - 1), lag, harmonics)
            design[:, 1] /= n
            ahead = line_harmonic_design(test - (n - 1), lag, harmonics)
            ahead[:, 1] /= n
            weighted = design * root[:, None]
            coef = np.linalg.solve(weighted.T @ weighted, weighted.T @ (y[train] * root[:, None]))
            total += float(np.sum((y[test] - ahead @ coef) ** 2))
        errors[half_life] = total
    return min(errors, key=errors.__getitem__)


def _simplest(
    scores: Sequence[tuple[float, int, float]],
    blocks: Mapping[float, np.ndarray],
    line_sse: float,
    settings: TeleweldParams,
) -> tuple[float, int, float]:
    """The fundamental of the best period, then its fewest harmonics that predict as well.

    A multiple m·P of the fundamental P (m = 2, 3, 4) predicts as well as P, and a little
    better where alternate repetitions differ or the cadence drifts, but it is P that a
    welder repeats: a divisor of the best period wins if its best error is within
    ``period_tolerance`` of the weave's (the line's error) of the best (the largest such m).
    The harmonics: the fewest whose error exceeds the period's best by no more than
    ``standard_errors`` standard errors of the difference (its spread over the test blocks,
    the one-standard-error rule), plus ``tolerance`` of the best: a shape under heavy wobble
    keeps few degrees of freedom, a clean Christmas tree as many as its corners need.
    """
    best_of: dict[float, float] = {}
    for lag, _, sse in scores:
        best_of[lag] = min(sse, best_of.get(lag, math.inf))
    top = min(best_of, key=best_of.__getitem__)
    limit = best_of[top] + settings.period_tolerance * line_sse
    chosen, chosen_m = top, 1
    for lag, sse in best_of.items():
        m = round(top / lag)
        if m >= 2 and abs(top / lag - m) <= 0.05 * m and sse <= limit:
            if m > chosen_m or (m == chosen_m and sse < best_of[chosen]):
                chosen, chosen_m = lag, m
    table = blocks[chosen]
    totals = table.sum(axis=1)
    best_h = int(np.argmin(totals[1:])) + 1
    for h in range(1, best_h + 1):
        difference = table[h] - table[best_h]
        spread = float(np.std(difference, ddof=1) * math.sqrt(difference.size))
        slack = settings.standard_errors * spread + settings.tolerance * totals[best_h]
        if totals[h] <= totals[best_h] + slack + 1e-9 * line_sse:
            return chosen, h, float(totals[h])
    return chosen, best_h, float(totals[best_h])


class CrossValidatedPattern:
    """Period strategy: one :class:`PatternChoice` for all pattern axes (:func:`choose_pattern`).

    Parameters
    ----------
    settings : TeleweldParams, optional
        The search.
    """

    def __init__(self, settings: TeleweldParams | None = None) -> None:
        self.settings = settings if settings is not None else TeleweldParams()

    def estimate(
        self, residuals: Mapping[str, np.ndarray], params: ExtrapolationParams
    ) -> dict[str, PeriodEstimate]:
        """The same choice for every axis; NoPatternError if no pattern predicts.

        The residuals serve as the measured positions too: the line is part of every
        cross-validated model, so adding it back changes no prediction error.
        """
        joint = np.column_stack(list(residuals.values()))
        choice = choose_pattern(joint, joint, params, self.settings)
        return dict.fromkeys(residuals, choice)


class HarmonicLeastSquares:
    """Shape strategy: the line and H harmonics of the chosen period, fitted on the window.

    Weighted least squares, the weight halving every ``half_life_s`` of the choice back from
    activation (``recent_half_life_s`` or uniform, whichever predicted the held-out motion
    better): the shape and phase at the press count most where a welder's rhythm and width
    drift, the whole window averages the wobble where they do not.

    Parameters
    ----------
    settings : TeleweldParams, optional
        ``recent_half_life_s``.
    """

    def __init__(self, settings: TeleweldParams | None = None) -> None:
        self.settings = settings if settings is not None else TeleweldParams()
        self._cache: tuple[tuple[int, float, int, float], np.ndarray, np.ndarray] | None = None

    def fit(
        self, linear: LinearFit, estimate: PeriodEstimate, params: ExtrapolationParams
    ) -> tuple[HarmonicShape, np.ndarray | None, LinearFit]:
        """The joint fit; no supporting points (``None``)."""
        harmonics = int(getattr(estimate, "harmonics", 1)) or 1
        residual = linear.residual
        n = residual.shape[0]
        k = np.arange(n) - (n - 1.0)
        y = linear.intercept + linear.slope * k * linear.sample_time + residual
        half_life_s = getattr(estimate, "half_life_s", self.settings.recent_half_life_s)
        half_life = half_life_s / linear.sample_time
        root_weight = np.exp2(k / (2.0 * half_life))  # k <= 0: sqrt of 2^(k / half-life)
        key = (n, float(estimate.lag), harmonics, half_life_s)
        if self._cache is None or self._cache[0] != key:
            design = line_harmonic_design(k, estimate.lag, harmonics) * root_weight[:, None]
            q, r = np.linalg.qr(design)
            self._cache = (key, q, r)
        _, q, r = self._cache
        coef = solve_triangular(r, q.T @ (y * root_weight))
        intercept, slope = float(coef[0]), float(coef[1]) / linear.sample_time
        refitted = LinearFit(
            intercept=intercept,
            slope=slope,
            residual=y - (intercept + slope * k * linear.sample_time),
            sample_time=linear.sample_time,
        )
        return HarmonicShape(estimate.lag, coef[2::2], coef[3::2]), None, refitted


class C2Blend:
    """Blend strategy: a quintic from the measured state onto the model (:func:`quintic_onto`).

    The hand's p99 per-step velocity change over the last second bounds the command's, split
    over the axes by :meth:`prepare` so that the x-y-z step keeps within it too.

    Parameters
    ----------
    settings : TeleweldParams, optional
        State window and transition durations.
    """

    def __init__(self, settings: TeleweldParams | None = None) -> None:
        self.settings = settings if settings is not None else TeleweldParams()
        self._bounds: np.ndarray | None = None

    def prepare(self, window: np.ndarray, params: ExtrapolationParams) -> None:
        """Split the hand's p99 per-step velocity change over the axes (:func:`step_bounds`)."""
        self._bounds = step_bounds(window, round(1.0 / params.sample_time))

    def fit(
        self, measured: np.ndarray, unblended: AxisExtrapolation, params: ExtrapolationParams
    ) -> QuinticBlend:
        """The shortest C2 transition within the hand's own per-step velocity change."""
        s, T = self.settings, params.sample_time
        shortest = max(1, round(s.transition_min_s / T))
        if self._bounds is not None:
            bound = float(self._bounds[AXES.index(unblended.name)])
        else:
            bound = float(hand_step_bound(measured, round(1.0 / T)))
        return quintic_onto(
            measured,
            unblended.values,
            bound=bound,
            state_window=s.state_window,
            shortest=shortest,
            longest=max(shortest, round(s.transition_max_s / T)),
        )


def teleweld_method(
    params: ExtrapolationParams | None = None,
    *,
    axes: Sequence[str] = ("y", "z"),
    settings: TeleweldParams | None = None,
) -> Extrapolator:
    """The default method: cross-validated period and harmonics, C2 transition.

    Parameters
    ----------
    params : ExtrapolationParams, optional
        Parameters; Table 1 by default.
    axes : sequence of str
        Extrapolated axes; ``("x", "y", "z")`` continues the distance to the plane too.
    settings : TeleweldParams, optional
        The plausible period range and the search.

    Returns
    -------
    Extrapolator
        The method.
    """
    settings = settings if settings is not None else TeleweldParams()
    return Extrapolator(
        params,
        name="teleweld",
        decision=JointDecision(),
        period=CrossValidatedPattern(settings),
        shape=HarmonicLeastSquares(settings),
        amplitude=NoAmplitudeCorrection(),
        blend=C2Blend(settings),
        axes=axes,
        blend_held=True,
    )
