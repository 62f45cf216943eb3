"""A fixed-size ring buffer of poses: the commanded trajectory the fit looks back on."""

from __future__ import annotations

import numpy as np

__all__ = ["PoseHistory"]


class PoseHistory:
    """The last ``capacity`` poses, allocated once; pushing costs the same every cycle.

    Parameters
    ----------
    capacity : int
        How many poses are kept.
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._buffer = np.zeros((capacity, 6))
        self._next = 0
        self.count = 0

    def push(self, pose: np.ndarray) -> None:
        """Append one pose, overwriting the oldest once full."""
        self._buffer[self._next] = pose
        self._next = (self._next + 1) % self.capacity
        self.count += 1

    def __len__(self) -> int:
        return min(self.count, self.capacity)

    def latest(self, n: int) -> np.ndarray:
        """The last ``n`` poses, oldest first, as a new contiguous array."""
        if not 0 < n <= len(self):
            raise ValueError(f"n must be in [1, {len(self)}], got {n}")
        start = (self._next - n) % self.capacity
        if start + n <= self.capacity:
            return self._buffer[start : start + n].copy()
        return np.concatenate((self._buffer[start:], self._buffer[: self._next]))
