"""The truth of the real track: what the person did next, and the score against it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from teleweld.evaluate._metrics import (
    PHASE_POINTS,
    activation_jump,
    align_periods,
    analyse_settled,
    output_period,
)
from teleweld.evaluate._real_cases import RealCase

__all__ = ["ContinuationTruth", "continuation_truth", "fold_mean_period", "score_real"]


def fold_mean_period(yz: np.ndarray, period: float, n: int = PHASE_POINTS) -> np.ndarray:
    """The mean period of a detrended signal: every whole period read on one phase grid.

    Parameters
    ----------
    yz : array_like, shape (M, c)
        The signal (travel already removed).
    period : float
        Period in samples (≥ 2, at most M − 1).
    n : int
        Phase points.

    Returns
    -------
    ndarray, shape (n, c)
        mean over j of yz(j·P + P·i/n), i = 0..n−1 (linear interpolation), mean removed.
    """
    yz = np.asarray(yz, dtype=float)
    if not 2 <= period <= yz.shape[0] - 1:
        raise ValueError(f"period must be in [2, {yz.shape[0] - 1}] samples, got {period!r}")
    whole = int((yz.shape[0] - 1) // period)
    grid = np.arange(yz.shape[0], dtype=float)
    phase = period * np.arange(n) / n
    stack = []
    for j in range(whole):
        pos = j * period + phase
        stack.append(np.column_stack([np.interp(pos, grid, yz[:, c]) for c in range(yz.shape[1])]))
    mean = np.mean(stack, axis=0)
    return mean - mean.mean(axis=0)


@dataclass(frozen=True)
class ContinuationTruth:
    """What the person did after activation, measured from the continuation alone.

    Attributes
    ----------
    period_samples : float
        ACF period of the continuation (nan for a line).
    shape : ndarray, shape (n, 2)
        Mean period of the detrended continuation (zeros for a line).
    width_mm : float
        Peak-to-peak of ``shape`` across the continuation's travel direction.
    velocity : ndarray, shape (2,)
        Mean travel velocity of the continuation (mm/s).
    """

    period_samples: float
    shape: np.ndarray
    width_mm: float
    velocity: np.ndarray


def continuation_truth(
    yz: np.ndarray, sample_time: float, *, is_pattern: bool = True, n: int = PHASE_POINTS
) -> ContinuationTruth:
    """Period, mean period shape and width of a continuation (y, z).

    The period is :func:`~teleweld.evaluate.output_period` of the continuation (the same
    estimator the harness applies to every output); the shape is
    :func:`fold_mean_period` over its whole periods after a least-squares line is removed.

    Parameters
    ----------
    yz : array_like, shape (M, 2)
        The continuation.
    sample_time : float
        T (s).
    is_pattern : bool
        False for a line case (no period, flat shape).
    n : int
        Phase points.

    Returns
    -------
    ContinuationTruth
    """
    yz = np.asarray(yz, dtype=float)
    if yz.ndim != 2 or yz.shape[1] != 2:
        raise ValueError(f"yz must have shape (M, 2), got {yz.shape}")
    k = np.arange(yz.shape[0], dtype=float)
    design = np.column_stack([np.ones_like(k), k])
    coef, *_ = np.linalg.lstsq(design, yz, rcond=None)
    velocity = coef[1] / sample_time
    if not is_pattern:
        return ContinuationTruth(math.nan, np.zeros((n, 2)), 0.0, velocity)
    period = output_period(yz)
    if not math.isfinite(period):
        raise ValueError("the continuation has no period of its own; it cannot be a truth")
    shape = fold_mean_period(yz - design @ coef, period, n)
    v = float(np.hypot(*velocity))
    lateral = np.array([velocity[1], -velocity[0]]) / v if v > 1e-9 else np.array([1.0, 0.0])
    proj = shape @ lateral
    return ContinuationTruth(period, shape, float(proj.max() - proj.min()), velocity)


def score_real(
    model: Any,
    case: RealCase,
    truth: ContinuationTruth,
    *,
    settle_samples: int | None = None,
) -> dict[str, Any]:
    """Score one fitted model against the continuation of a real case.

    Parameters
    ----------
    model : Model
        Fitted on ``case.poses[: case.activation_index + 1]``.
    case : RealCase
        The case.
    truth : ContinuationTruth
        From :func:`continuation_truth` on ``case.continuation``.
    settle_samples : int, optional
        Samples after activation (default :data:`~teleweld.evaluate.SETTLE_S` at the case's
        sample time) skipped by the period and shape metrics; the output they
        read is the model over as many samples after them as the continuation has.

    Returns
    -------
    dict
        ``mode``, ``decision_correct``, ``output_period_s``, ``true_period_s``,
        ``period_error_pct`` (signed), ``period_abs_error_pct``, ``shape_error_pct``
        (RMS distance after the best phase alignment over the true width),
        ``position_jump_mm``, ``velocity_jump_mm_s``; pattern errors are nan on a line.
    """
    T = case.sample_time
    horizon = case.continuation.shape[0]
    out = model.horizon(np.arange(horizon + 1))
    measured = case.poses[: case.activation_index + 1]
    p_jump, v_jump = activation_jump(measured[-2:], out, T)
    is_pattern = case.kind == "pattern"
    row: dict[str, Any] = {
        "mode": model.mode,
        "decision_correct": (model.mode == "pattern") == is_pattern,
        "position_jump_mm": p_jump,
        "velocity_jump_mm_s": v_jump,
        "true_period_s": truth.period_samples * T,
        "true_width_mm": truth.width_mm,
    }
    analysis = analyse_settled(
        model,
        horizon + 1,
        T,
        settle_samples=settle_samples,
        fallback_period=truth.period_samples,
    )
    row["output_period_s"] = analysis.period_samples * T
    if is_pattern:
        error = 100.0 * (analysis.period_samples / truth.period_samples - 1.0)
        _, rms = align_periods(analysis.period_yz, truth.shape)
        row["period_error_pct"] = error
        row["period_abs_error_pct"] = abs(error)
        row["shape_error_pct"] = 100.0 * rms / truth.width_mm
    else:
        row["period_error_pct"] = row["period_abs_error_pct"] = row["shape_error_pct"] = math.nan
    return row
