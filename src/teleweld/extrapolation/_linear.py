"""The linear direction of the weld: least squares by QR, Eq. (1)-(3)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg import solve_triangular

__all__ = ["LinearFit", "fit_linear_direction"]


@dataclass(frozen=True)
class LinearFit:
    """A straight line fitted to one axis over the fit window, and its residual.

    Time is measured from the activation instant (the last sample of the window), so
    ``intercept`` is the line's value at activation and the regressor stays well conditioned.

    Attributes
    ----------
    intercept : float
        π̃1, the line at the activation instant (mm).
    slope : float
        π̃2, the travel speed along this axis (mm/s).
    residual : ndarray, shape (N,)
        r = y − Ξ·π̃, Eq. (2).
    sample_time : float
        Sample time T of the window (s).
    """

    intercept: float
    slope: float
    residual: np.ndarray
    sample_time: float

    @property
    def residual_rms(self) -> float:
        """RMS of the residual (mm): the quantity compared with the tremor threshold."""
        return float(np.sqrt(np.mean(self.residual**2)))

    def line(self, k: np.ndarray | float) -> np.ndarray | float:
        """Continue the line k samples after activation, Eq. (3): π̃1 + π̃2·k·T."""
        return self.intercept + self.slope * (np.asarray(k, dtype=float) * self.sample_time)


@lru_cache(maxsize=16)
def _regressor_qr(n: int, sample_time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ξ = [1, t_k] and its QR factors, computed once per window length (read-only).

    Like the spline's cyclic system, they depend on N and T alone.
    """
    t = (np.arange(n, dtype=float) - (n - 1)) * sample_time
    regressor = np.column_stack([np.ones_like(t), t])
    q, r = np.linalg.qr(regressor)
    for array in (regressor, q, r):
        array.setflags(write=False)
    return regressor, q, r


def fit_linear_direction(y: np.ndarray, sample_time: float) -> LinearFit:
    """Fit the linear motion component of one axis, Eq. (1)-(2).

    Solves y = Ξ·π + r in the least-squares sense by a QR decomposition of the regressor
    Ξ = [1, t_k] (Eq. 1), with t_k = (k − N + 1)·T relative to the last sample, and forms the
    residual r = y − Ξ·π̃ (Eq. 2). The QR factors of Ξ depend on N and T only and are cached.

    Parameters
    ----------
    y : array_like, shape (N,)
        Uniformly sampled values of one axis, the last one at the activation instant.
    sample_time : float
        Sample time T in seconds.

    Returns
    -------
    LinearFit
        Intercept at activation, slope per second and the residual.

    Examples
    --------
    >>> import numpy as np
    >>> fit = fit_linear_direction(2.0 + 0.5 * np.arange(11) * 0.1, 0.1)
    >>> round(fit.intercept, 12), round(fit.slope, 12)
    (2.5, 0.5)
    """
    y = np.asarray(y, dtype=float)
    if y.ndim != 1:
        raise ValueError(f"y must be one-dimensional, got shape {y.shape}")
    if y.size < 2:
        raise ValueError(f"y needs at least 2 samples for a line, got {y.size}")
    if not sample_time > 0:
        raise ValueError(f"sample_time must be positive, got {sample_time!r}")
    regressor, q, r = _regressor_qr(y.size, float(sample_time))
    pi = solve_triangular(r, q.T @ y)
    residual = y - regressor @ pi
    return LinearFit(
        intercept=float(pi[0]), slope=float(pi[1]), residual=residual, sample_time=sample_time
    )
