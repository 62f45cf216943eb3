"""The blending term that joins the extrapolation to the last measured sample, Eq. (20)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Blend"]


@dataclass(frozen=True)
class Blend:
    """A decaying correction ε_k = p·e^(−τk) + q·k·e^(−λk), added to an axis's extrapolation.

    The paper's blend (Eq. 20) is the case q = 0, sized so that the extrapolation at the
    activation sample (k = 0) equals the last measured value. A nonzero q also matches the
    velocity: dε/dk at k = 0 is q − τ·p; the velocity term peaks at k = 1/λ with
    q/(λ·e).

    Attributes
    ----------
    position : float
        p = ε_0 (mm).
    linear : float
        q (mm per sample).
    decay : float
        τ per sample (position term).
    linear_decay : float
        λ per sample (velocity term).
    """

    position: float = 0.0
    linear: float = 0.0
    decay: float = 0.02
    linear_decay: float = 0.1

    def value(self, k: float) -> float:
        """ε_k at one sample index (constant time)."""
        out = 0.0
        if self.position != 0.0:
            out += self.position * math.exp(-self.decay * k)
        if self.linear != 0.0:
            out += self.linear * k * math.exp(-self.linear_decay * k)
        return out

    def values(self, k: np.ndarray) -> np.ndarray:
        """ε_k at many sample indices."""
        k = np.asarray(k, dtype=float)
        return self.position * np.exp(-self.decay * k) + self.linear * k * np.exp(
            -self.linear_decay * k
        )
