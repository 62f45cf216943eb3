"""Straight line or pattern: the residual RMS against the tremor threshold (Section 3.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MotionDecision", "classify_residual", "principal_rms", "residual_rms"]


@dataclass(frozen=True)
class MotionDecision:
    """Whether a residual holds an intended periodic pattern or only tremor.

    Attributes
    ----------
    is_pattern : bool
        True if the residual RMS exceeds the threshold.
    residual_rms_mm : float
        The measured RMS (mm).
    threshold_mm : float
        The threshold it was compared with (mm).
    """

    is_pattern: bool
    residual_rms_mm: float
    threshold_mm: float

    @property
    def mode(self) -> str:
        """``"pattern"`` or ``"line"``."""
        return "pattern" if self.is_pattern else "line"


def residual_rms(residual: np.ndarray) -> float:
    """RMS of a residual.

    For a two-dimensional residual of shape (N, k) this is the RMS of the Euclidean distance
    of each sample to the fitted line, sqrt(mean(Σ_axes r²)).

    Parameters
    ----------
    residual : array_like, shape (N,) or (N, k)
        Residual after removing the linear direction, Eq. (2).

    Returns
    -------
    float
        The RMS in the residual's unit.
    """
    r = np.asarray(residual, dtype=float)
    if r.ndim == 1:
        return float(np.sqrt(np.mean(r**2)))
    return float(np.sqrt(np.mean(np.sum(r**2, axis=1))))


def classify_residual(residual: np.ndarray, threshold_mm: float) -> MotionDecision:
    """Decide between straight line and periodic pattern (Section 3.1).

    The paper continues an axis as a straight line, Eq. (3), if the RMS of its residual is at
    or below the tremor threshold (3 mm for its welder, whose tremor was 2.5 mm RMS), and
    looks for a periodic pattern otherwise.

    Parameters
    ----------
    residual : array_like, shape (N,) or (N, k)
        Residual of one axis, or of k axes judged together (distance to the line).
    threshold_mm : float
        Tremor threshold in mm.

    Returns
    -------
    MotionDecision
        The decision with the measured RMS.
    """
    if not threshold_mm >= 0:
        raise ValueError(f"threshold_mm must be >= 0, got {threshold_mm!r}")
    rms = residual_rms(residual)
    return MotionDecision(
        is_pattern=rms > threshold_mm, residual_rms_mm=rms, threshold_mm=threshold_mm
    )


def principal_rms(residual: np.ndarray) -> float:
    """RMS of a multi-axis residual along its principal direction.

    sqrt of the largest eigenvalue of the residual's second-moment matrix RᵀR/N: the RMS of
    the motion along the direction in which it is largest. Rotation invariant (a weave at 45°
    in the y-z plane is judged like one along y) and equal to the per-axis RMS σ for
    isotropic tremor, where the distance RMS would be σ·√k.

    Parameters
    ----------
    residual : array_like, shape (N, k)
        Residual of k axes.

    Returns
    -------
    float
        The principal RMS.
    """
    r = np.asarray(residual, dtype=float)
    if r.ndim == 1:
        return residual_rms(r)
    moment = r.T @ r / r.shape[0]
    return float(np.sqrt(max(np.linalg.eigvalsh(moment)[-1], 0.0)))
