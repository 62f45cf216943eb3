"""The periodic cubic spline of one period of the residual, Eq. (6)-(16)."""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from teleweld.extrapolation._errors import InsufficientDataError
from teleweld.extrapolation._params import sample_words

__all__ = ["CyclicSplineSystem", "PeriodicSpline", "spline_through_last_period"]


class CyclicSplineSystem:
    """The precomputed cyclic tridiagonal system of a closed spline, Eq. (8)-(9).

    With equidistant supporting points the system for the quadratic coefficients c_i reads
    h·c_(i−1) + 4h·c_i + h·c_(i+1) = (3/h)·(a_(i+1) − 2a_i + a_(i−1)), indices modulo n
    (4h on the diagonal, h on the off-diagonals and in the corners). With h factored out, the
    matrix depends on n alone, so its inverse is computed once here and reused for every fit.

    Parameters
    ----------
    n : int
        Number of supporting points (and of spline segments) per period, n ≥ 3.
    """

    def __init__(self, n: int) -> None:
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 3:
            raise ValueError(f"n must be an integer >= 3, got {n!r}")
        self.n = int(n)
        matrix = 4.0 * np.eye(self.n)
        for i in range(self.n):
            matrix[i, (i + 1) % self.n] += 1.0
            matrix[i, (i - 1) % self.n] += 1.0
        self.matrix = matrix
        self.inverse = np.linalg.inv(matrix)

    def quadratic_coefficients(self, a: np.ndarray, h: float) -> np.ndarray:
        """Solve for c_i given the values a_i and the spacing h, Eq. (8).

        Parameters
        ----------
        a : ndarray, shape (n,)
            Spline values at the supporting points.
        h : float
            Spacing of the supporting points (any unit; samples in this package).

        Returns
        -------
        ndarray, shape (n,)
            The coefficients c_i (half the second derivative at the supporting points).
        """
        second_difference = np.roll(a, -1) - 2.0 * a + np.roll(a, 1)
        return (3.0 / (h * h)) * (self.inverse @ second_difference)

    def coefficient_matrices(self, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Matrices that map the values a to the coefficients b, c, d of Eq. (6).

        Every coefficient of the spline is linear in the values at the supporting points:
        b = B·a, c = C·a, d = D·a (Eq. 8 and 11-15), with the shift S (S·a)_i = a_(i+1).

        Parameters
        ----------
        h : float
            Spacing of the supporting points.

        Returns
        -------
        B, C, D : ndarray, shape (n, n)
        """
        eye = np.eye(self.n)
        shift = np.roll(eye, -1, axis=0)
        second_difference = shift - 2.0 * eye + np.roll(eye, 1, axis=0)
        c = (3.0 / (h * h)) * (self.inverse @ second_difference)
        b = (shift - eye) / h - h * (shift @ c + 2.0 * c) / 3.0
        d = (shift @ c - c) / (3.0 * h)
        return b, c, d

    def basis(self, phase: np.ndarray, h: float) -> np.ndarray:
        """The spline's basis at given phases: S(φ) = basis(φ) @ a for values a.

        Row m holds B_i(φ_m), the spline through the i-th unit vector, for i = 0 … n−1.

        Parameters
        ----------
        phase : ndarray, shape (M,)
            Phases (samples); they wrap with the period n·h.
        h : float
            Spacing of the supporting points.

        Returns
        -------
        ndarray, shape (M, n)
        """
        b, c, d = self.coefficient_matrices(h)
        phi = np.mod(np.asarray(phase, dtype=float), self.n * h)
        i = np.minimum((phi / h).astype(int), self.n - 1)
        u = (phi - i * h)[:, None]
        rows = np.eye(self.n)[i]
        return rows + u * (b[i] + u * (c[i] + u * d[i]))


class PeriodicSpline:
    """A closed cubic spline over one period, Eq. (6).

    S_i(u) = a_i + b_i·u + c_i·u² + d_i·u³ with u = φ − i·h on segment i, for a phase φ in
    [0, n·h); the phase wraps, so the spline repeats for an unlimited time.

    Parameters
    ----------
    values : array_like, shape (n,)
        Values a_i at the supporting points φ_i = i·h.
    h : float
        Spacing of the supporting points (samples; need not be an integer).
    system : CyclicSplineSystem, optional
        The precomputed system for this n; built if not given.
    """

    def __init__(
        self, values: np.ndarray, h: float, system: CyclicSplineSystem | None = None
    ) -> None:
        a = np.array(values, dtype=float)
        if a.ndim != 1 or a.size < 3:
            raise ValueError(f"values must be a 1-D array of at least 3 points, got {a.shape}")
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"h must be a positive finite spacing, got {h!r}")
        if not np.all(np.isfinite(a)):
            raise ValueError("values must be finite")
        if system is None:
            system = CyclicSplineSystem(a.size)
        elif system.n != a.size:
            raise ValueError(f"system is for n={system.n}, but {a.size} values were given")
        c = system.quadratic_coefficients(a, h)
        a_next, c_next = np.roll(a, -1), np.roll(c, -1)
        self.a = a
        self.b = (a_next - a) / h - h * (c_next + 2.0 * c) / 3.0  # Eq. (11)-(13)
        self.c = c
        self.d = (c_next - c) / (3.0 * h)  # Eq. (14)-(15)
        self.h = float(h)
        self.n = a.size
        self.period = self.n * self.h
        # Plain Python copies for the constant-time scalar path of the 4 ms cycle.
        self._coefficients = list(
            zip(self.a.tolist(), self.b.tolist(), self.c.tolist(), self.d.tolist(), strict=True)
        )

    def __call__(self, phase: np.ndarray | float) -> np.ndarray:
        """Evaluate the spline at phases (samples), vectorised; phases wrap with the period."""
        phi = np.mod(np.asarray(phase, dtype=float), self.period)
        i = np.minimum((phi / self.h).astype(int), self.n - 1)
        u = phi - i * self.h
        return self.a[i] + u * (self.b[i] + u * (self.c[i] + u * self.d[i]))

    def value(self, phase: float) -> float:
        """Evaluate the spline at one phase in constant time (no array allocation)."""
        phi = math.fmod(phase, self.period)
        if phi < 0.0:
            phi += self.period
        i = int(phi / self.h)
        if i >= self.n:
            i = self.n - 1
        u = phi - i * self.h
        a, b, c, d = self._coefficients[i]
        return a + u * (b + u * (c + u * d))

    def derivative(self, phase: np.ndarray | float) -> np.ndarray:
        """First derivative dS/dφ (per sample) at phases, vectorised."""
        phi = np.mod(np.asarray(phase, dtype=float), self.period)
        i = np.minimum((phi / self.h).astype(int), self.n - 1)
        u = phi - i * self.h
        return self.b[i] + u * (2.0 * self.c[i] + 3.0 * u * self.d[i])

    @cached_property
    def knots(self) -> np.ndarray:
        """Phases of the supporting points, i·h (samples)."""
        return np.arange(self.n) * self.h

    def extremes_on_samples(self) -> tuple[float, float]:
        """max_k S and min_k S over the integer sample phases of one period, as in Eq. (17)."""
        s = self(np.arange(math.ceil(self.period)))
        return float(s.max()), float(s.min())


def spline_through_last_period(
    residual: np.ndarray,
    lag: float,
    system: CyclicSplineSystem,
    *,
    sample_time: float | None = None,
) -> tuple[PeriodicSpline, np.ndarray]:
    """The paper's spline: n supporting points over the last period before activation.

    The period ends at the activation sample (the last one, index N−1) and starts at
    index N−1−P. The n supporting points lie at N−1−P + i·h with h = P/n (h need not be an
    integer: the residual is then read by linear interpolation between samples). The first
    point takes the mean of the residual at the start and at the end of the period, so the
    spline closes, Eq. (7); the others take the residual at their position, Eq. (8).

    Parameters
    ----------
    residual : ndarray, shape (N,)
        The residual of one axis over the fit window.
    lag : float
        The period P in samples.
    system : CyclicSplineSystem
        The precomputed system for n supporting points.

    Returns
    -------
    spline : PeriodicSpline
        The spline; its phase 0 is the start of the last period, so the activation sample
        is at phase P ≡ 0 and the k-th sample after it at phase k.
    positions : ndarray, shape (n,)
        Window indices of the supporting points (for plots).
    """
    residual = np.asarray(residual, dtype=float)
    n_samples = residual.shape[0]
    start = n_samples - 1 - lag
    if start < 0:
        raise InsufficientDataError(
            f"the fit window has {sample_words(n_samples, sample_time)}, one period needs "
            f"{sample_words(lag, sample_time)}"
        )
    h = lag / system.n
    positions = start + np.arange(system.n) * h
    values = np.interp(positions, np.arange(n_samples), residual)
    values[0] = 0.5 * (values[0] + residual[-1])  # Eq. (7): close the period by the mean
    return PeriodicSpline(values, h, system), positions
