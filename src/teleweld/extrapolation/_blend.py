"""The blending term that joins the extrapolation to the last measured sample, Eq. (20)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Blend"]


@dataclass(frozen=True)
class Blend:
    """A decaying correction ε_k = (p + q·k)·e^(−τk), added to an axis's extrapolation.

    The paper's blend (Eq. 20) is the case q = 0, sized so that the extrapolation at the
    activation sample (k = 0) equals the last measured value. A nonzero q also matches the
    velocity: dε/dk at k = 0 is q − τ·p.

    Attributes
    ----------
    position : float
        p = ε_0 (mm).
    linear : float
        q (mm per sample).
    decay : float
        τ per sample.
    """

    position: float = 0.0
    linear: float = 0.0
    decay: float = 0.02

    def value(self, k: float) -> float:
        """ε_k at one sample index (constant time)."""
        if self.position == 0.0 and self.linear == 0.0:
            return 0.0
        return (self.position + self.linear * k) * math.exp(-self.decay * k)

    def values(self, k: np.ndarray) -> np.ndarray:
        """ε_k at many sample indices."""
        k = np.asarray(k, dtype=float)
        return (self.position + self.linear * k) * np.exp(-self.decay * k)
