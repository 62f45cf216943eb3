"""Baselines behind the same interface as :class:`PoseFilter`, to measure it against."""

from __future__ import annotations

import numpy as np

from teleweld.filtering._base import _GatedFilter
from teleweld.filtering._params import N_AXES, FilterOutput, FilterParams

__all__ = ["HoldLastFrame", "LinearInterpolationLate"]


class HoldLastFrame(_GatedFilter):
    """Zero-order hold: every cycle outputs the newest accepted frame.

    Velocity and acceleration are reported as zero (the output is piecewise constant); the
    position steps at every frame. Status, frame checks and the stale hold are those of
    :class:`PoseFilter`.

    Parameters
    ----------
    params : FilterParams, optional
        Only the timing fields are used.
    """

    def __init__(self, params: FilterParams | None = None) -> None:
        super().__init__(params)
        self._frame = np.zeros(N_AXES)

    def _fuse(self, t: float, z: np.ndarray, reinit: bool) -> None:
        self._frame[:] = z

    def _evaluate(self, t: float, out: FilterOutput) -> None:
        out.position[:] = self._frame
        out.velocity.fill(0.0)
        out.acceleration.fill(0.0)

    def _enter_stale(self, hold: np.ndarray) -> None:
        hold[:] = self._frame


class LinearInterpolationLate(_GatedFilter):
    r"""Linear interpolation between the last two frames, played one frame late.

    When frame k (time :math:`t_k`) arrives, the output runs linearly from frame k-1 to
    frame k during :math:`[t_k, 2t_k - t_{k-1}]` and then holds frame k until the next frame
    (after a start, from the held position over one ``frame_period_s``):

    .. math:: y(t) = p_{k-1} + (p_k - p_{k-1})\,
        \mathrm{clip}\!\left(\frac{t - t_k}{t_k - t_{k-1}}, 0, 1\right).

    So it is continuous in position (up to the jitter of the frame interval) with a lag of
    about one frame period, and its velocity steps at every frame. Velocity is the segment's
    slope (zero while holding), acceleration is zero.

    Parameters
    ----------
    params : FilterParams, optional
        Only the timing fields are used.
    """

    def __init__(self, params: FilterParams | None = None) -> None:
        super().__init__(params)
        self._p0 = np.zeros(N_AXES)
        self._p1 = np.zeros(N_AXES)
        self._slope = np.zeros(N_AXES)
        self._t0 = 0.0
        self._t1 = 0.0
        self._out = np.zeros(N_AXES)  # last output position, the start after a stale period

    def _fuse(self, t: float, z: np.ndarray, reinit: bool) -> None:
        if reinit:
            # first frame: hold it; after stale: run from the held position to the frame
            start = self._out if self._started else z
            self._p0[:] = start
            self._t0 = t - self.params.frame_period_s
        else:
            self._p0[:] = self._p1
            self._t0 = self._t1
        self._p1[:] = z
        self._t1 = t
        np.subtract(self._p1, self._p0, out=self._slope)
        span = self._t1 - self._t0
        if span > 0.0:
            self._slope /= span
        else:  # times so large that one frame period is below their resolution: hold
            self._slope.fill(0.0)

    def _evaluate(self, t: float, out: FilterOutput) -> None:
        span = self._t1 - self._t0
        s = (t - self._t1) / span if span > 0.0 else 1.0
        pos = out.position
        if s <= 0.0:
            pos[:] = self._p0
            out.velocity.fill(0.0)
        elif s >= 1.0:
            pos[:] = self._p1
            out.velocity.fill(0.0)
        else:
            np.multiply(self._slope, t - self._t1, out=pos)
            pos += self._p0
            out.velocity[:] = self._slope
        out.acceleration.fill(0.0)
        self._out[:] = pos

    def _enter_stale(self, hold: np.ndarray) -> None:
        hold[:] = self._out
