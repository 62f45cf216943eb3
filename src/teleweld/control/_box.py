"""The input box: the space the tracked dummy torch can move in."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["InputBox"]


@dataclass(frozen=True)
class InputBox:
    """An axis-aligned box for the hand (mm, input-device frame).

    The paper's device offers 527 × 296 × 300 mm; here x (depth, 300 mm), y (527 mm) and
    z (296 mm), centred on ``center``.

    Parameters
    ----------
    center : tuple of 3 floats
        Centre of the box (x, y, z).
    size : tuple of 3 floats
        Edge lengths along x, y, z.
    warning_margin_mm : float
        Distance to a wall at which the operator is warned to press the footswitch.
    """

    center: tuple[float, float, float] = (150.0, 0.0, 0.0)
    size: tuple[float, float, float] = (300.0, 527.0, 296.0)
    warning_margin_mm: float = 30.0

    def __post_init__(self) -> None:
        if len(self.center) != 3 or len(self.size) != 3 or min(self.size) <= 0:
            raise ValueError("center and size must be 3 numbers each, size positive")
        if not 0 < self.warning_margin_mm < min(self.size) / 2:
            raise ValueError(
                f"warning_margin_mm must be in (0, {min(self.size) / 2:g}), "
                f"got {self.warning_margin_mm!r}"
            )

    @property
    def low(self) -> np.ndarray:
        """The box's lower corner."""
        return np.asarray(self.center) - 0.5 * np.asarray(self.size)

    @property
    def high(self) -> np.ndarray:
        """The box's upper corner."""
        return np.asarray(self.center) + 0.5 * np.asarray(self.size)

    def distance_to_wall(self, position: np.ndarray) -> float:
        """Distance (mm) from a position (x, y, z) to the nearest wall; negative outside."""
        p = np.asarray(position, dtype=float)[:3]
        return float(np.min(np.minimum(p - self.low, self.high - p)))

    def near_edge(self, position: np.ndarray) -> bool:
        """True when the hand is within the warning margin of a wall (or outside)."""
        return self.distance_to_wall(position) <= self.warning_margin_mm
