"""A periodic shape as a truncated Fourier series, and its least-squares design."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["HarmonicShape", "line_harmonic_design"]


def line_harmonic_design(
    k: np.ndarray, lag: float, harmonics: int, *, chirp: float = 0.0
) -> np.ndarray:
    """Columns [1, k, cos(2π·1·φ(k)), sin(2π·1·φ(k)), …, cos(2π·H·φ(k)), sin(2π·H·φ(k))].

    φ(k) = k/P, or with a ``chirp`` β, φ(k) = k/P + β·k²/2: the frequency 1/P + β·k drifts
    linearly and is 1/P at k = 0 (the activation sample), where the phase is 0 either way.
    The first 2 + 2h columns are the design of the model with h harmonics, so one QR
    factorisation of the full design serves every h ≤ H (a prefix of the columns of A = QR is
    Q[:, :c]·R[:c, :c]).

    Parameters
    ----------
    k : ndarray, shape (M,)
        Sample indices (0 at activation, negative before it).
    lag : float
        Period P in samples at k = 0, > 0.
    harmonics : int
        H ≥ 0.
    chirp : float
        β, the change of the frequency per sample (cycles per sample²); 0: strictly periodic.

    Returns
    -------
    ndarray, shape (M, 2 + 2H)
    """
    k = np.asarray(k, dtype=float)
    if not lag > 0:
        raise ValueError(f"lag must be > 0, got {lag!r}")
    if harmonics < 0:
        raise ValueError(f"harmonics must be >= 0, got {harmonics!r}")
    out = np.empty((k.size, 2 + 2 * harmonics))
    out[:, 0] = 1.0
    out[:, 1] = k
    if harmonics:
        # e^(ihφ) as the h-th power of e^(iφ): one complex exponential per sample.
        if chirp:
            cycles = k / lag + 0.5 * chirp * k * k
            first = np.exp(2j * math.pi * (cycles - np.floor(cycles)))
        else:
            first = np.exp(1j * (2.0 * math.pi / lag) * np.mod(k, lag))
        powers = np.cumprod(np.broadcast_to(first[:, None], (k.size, harmonics)), axis=1)
        out[:, 2::2] = powers.real
        out[:, 3::2] = powers.imag
    return out


class HarmonicShape:
    """S(k) = Σ_h a_h·cos(2πhk/P) + b_h·sin(2πhk/P), h = 1 … H: one period, repeated.

    The shape is zero-mean over a period (the constant belongs to the line) and has phase 0
    at the activation sample, like the periodic spline of Eq. (6) that it replaces in the
    default method; H chosen per fit (a sinusoid gets one harmonic, a Christmas tree as many
    as its corners need).

    Parameters
    ----------
    lag : float
        Period P in samples.
    cosines, sines : array_like, shape (H,)
        a_h and b_h (mm).
    """

    def __init__(self, lag: float, cosines: np.ndarray, sines: np.ndarray) -> None:
        self.lag = float(lag)
        self.cosines = np.asarray(cosines, dtype=float).copy()
        self.sines = np.asarray(sines, dtype=float).copy()
        if not self.lag > 0 or self.cosines.shape != self.sines.shape or self.cosines.ndim != 1:
            raise ValueError(
                f"need lag > 0 and cosines, sines of one shape (H,), got {lag!r}, "
                f"{self.cosines.shape}, {self.sines.shape}"
            )
        self._omega = 2.0 * math.pi / self.lag
        self._terms = list(
            zip(
                range(1, self.cosines.size + 1),
                self.cosines.tolist(),
                self.sines.tolist(),
                strict=True,
            )
        )

    @property
    def harmonics(self) -> int:
        """H, the number of harmonics."""
        return int(self.cosines.size)

    def value(self, k: float) -> float:
        """S at one sample index (constant time for a given H: one cos, one sin).

        cos(hφ) and sin(hφ) by the angle-addition recurrence from cos φ and sin φ.
        """
        phase = math.fmod(k, self.lag) * self._omega
        c1, s1 = math.cos(phase), math.sin(phase)
        c, s, out = c1, s1, 0.0
        for _, a, b in self._terms:
            out += a * c + b * s
            c, s = c * c1 - s * s1, s * c1 + c * s1
        return out

    def __call__(self, k: np.ndarray) -> np.ndarray:
        """S at many sample indices."""
        k = np.asarray(k, dtype=float)
        if not self._terms:
            return np.zeros_like(k)
        angle = np.multiply.outer(
            np.mod(k, self.lag) * self._omega, np.arange(1, self.harmonics + 1)
        )
        return np.cos(angle) @ self.cosines + np.sin(angle) @ self.sines

    def extremes_on_samples(self) -> tuple[float, float]:
        """Largest and smallest value over one period, on the sample grid."""
        values = self(np.arange(math.ceil(self.lag)))
        return float(values.max()), float(values.min())
