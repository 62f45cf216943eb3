"""What every input filter shares: frame checks, counters, status and the stale hold."""

from __future__ import annotations

import logging
import math
from typing import Protocol, runtime_checkable

import numpy as np

from teleweld.filtering._params import (
    ANGLE_AXES,
    N_AXES,
    FilterOutput,
    FilterParams,
    FilterStatus,
)

__all__ = ["FrameFilter"]

_log = logging.getLogger("teleweld.filtering")


@runtime_checkable
class FrameFilter(Protocol):
    """The interface of every input filter: frames in as they arrive, one output per cycle."""

    def push_frame(self, t: float, pose: np.ndarray) -> bool:
        """Offer a camera frame; return whether it was accepted."""
        ...

    def step(self, t: float, out: FilterOutput | None = None) -> FilterOutput:
        """Produce the output of the cycle at time ``t``."""
        ...


class _GatedFilter:
    """Frame gating and status logic; subclasses supply ``_fuse`` and ``_evaluate``.

    Subclass contract
    -----------------
    ``_fuse(t, z, reinit)`` receives every accepted frame (angles already unwrapped),
    ``reinit`` True for the first frame and for the first frame after a stale period.
    ``_evaluate(t, out)`` writes position, velocity and acceleration of a cycle that is not
    stale; the stale hold and the status are done here.
    """

    def __init__(self, params: FilterParams | None = None) -> None:
        if params is None:
            params = FilterParams()
        if not isinstance(params, FilterParams):
            raise ValueError(
                f"params must be a FilterParams instance or None, got {type(params).__name__}"
            )
        self.params = params
        self.n_accepted = 0
        """Frames used."""
        self.n_rejected_nonfinite = 0
        """Frames rejected because the time or a pose value was NaN or infinite."""
        self.n_rejected_out_of_order = 0
        """Frames rejected because their time was not after the newest accepted frame's."""
        self.n_reinitialised = 0
        """Starts from a single frame: the first frame and each first frame after stale."""
        self._t_frame = -math.inf  # newest accepted frame time
        self._last_z = np.zeros(N_AXES)
        self._frames_since_init = 0
        self._started = False
        self._stale = False  # the last step was stale; the next frame re-initialises
        self._t_step = -math.inf
        self._hold = np.zeros(N_AXES)  # position held while stale
        self._z = np.zeros(N_AXES)  # scratch

    # -- frames ---------------------------------------------------------------------------
    def push_frame(self, t: float, pose: np.ndarray) -> bool:
        """Offer a camera frame.

        Parameters
        ----------
        t : float
            The frame's capture time, s, on the same clock as :meth:`step`.
        pose : array_like, shape (6,)
            x, y, z (mm) and a, b, c (deg).

        Returns
        -------
        bool
            True if the frame was used. A frame whose time or pose is NaN or infinite, or
            whose time is not after the newest accepted frame's (out of order or duplicate),
            is rejected and counted (``n_rejected_nonfinite``, ``n_rejected_out_of_order``).
            The first frame after a cycle reported ``stale`` re-initialises the filter
            (``n_reinitialised``).

        Raises
        ------
        ValueError
            If ``pose`` does not have shape (6,) -- that is a programming error, not bad data.
        """
        z = np.asarray(pose, dtype=float)
        if z.shape != (N_AXES,):
            raise ValueError(
                f"pose must have shape (6,) (x, y, z in mm; a, b, c in deg), got {z.shape}"
            )
        t = float(t)
        if not (math.isfinite(t) and np.isfinite(z).all()):
            self.n_rejected_nonfinite += 1
            _log.debug("frame at t=%r rejected: not finite", t)
            return False
        if t <= self._t_frame:
            self.n_rejected_out_of_order += 1
            _log.debug(
                "frame at t=%.6f s rejected: not after the newest frame (%.6f s)", t, self._t_frame
            )
            return False
        # Re-initialise only when a cycle has reported stale: a longer frame interval that no
        # cycle saw as stale was bridged, and the model's prediction over it is still valid.
        reinit = (not self._started) or self._stale
        zz = self._z
        zz[:] = z
        if self.params.wrap_angles and self._started:
            d = zz[ANGLE_AXES] - self._last_z[ANGLE_AXES]
            zz[ANGLE_AXES] = self._last_z[ANGLE_AXES] + (d + 180.0) % 360.0 - 180.0
        if reinit:
            self.n_reinitialised += 1
            self._frames_since_init = 0
            if self._started:
                _log.info("first frame after a stale period at t=%.6f s: re-initialising", t)
        self._fuse(t, zz, reinit)
        self._started = True
        self._stale = False
        self._t_frame = t
        self._last_z[:] = zz
        self._frames_since_init += 1
        self.n_accepted += 1
        return True

    # -- cycles ---------------------------------------------------------------------------
    def step(self, t: float, out: FilterOutput | None = None) -> FilterOutput:
        """Produce the output of the cycle at time ``t``.

        Parameters
        ----------
        t : float
            The cycle time, s; must increase from call to call.
        out : FilterOutput, optional
            Overwritten in place and returned (no allocation per cycle).

        Returns
        -------
        FilterOutput
            Position, velocity, acceleration and status of the cycle. While ``stale`` the
            position holds the last output and velocity and acceleration are zero; before the
            first frame all three are zero. Never NaN.

        Raises
        ------
        ValueError
            If ``t`` is not finite or not after the previous cycle's time.
        """
        t = float(t)
        if not math.isfinite(t) or t <= self._t_step:
            raise ValueError(
                f"t must be finite and after the previous cycle's t={self._t_step!r} s, got {t!r}"
            )
        if out is None:
            out = FilterOutput()
        out.t = t
        self._t_step = t
        if not self._started:
            out.position.fill(0.0)
            out.velocity.fill(0.0)
            out.acceleration.fill(0.0)
            out.status = FilterStatus.NOT_INITIALISED
            out.frame_age_s = math.inf
            return out
        age = t - self._t_frame
        out.frame_age_s = age
        if self._stale or age > self.params.max_dropout_s:
            if not self._stale:
                _log.warning("no frame for %.3f s at t=%.6f s: stale, holding", age, t)
                self._enter_stale(self._hold)
                self._stale = True
            out.position[:] = self._hold
            out.velocity.fill(0.0)
            out.acceleration.fill(0.0)
            out.status = FilterStatus.STALE
            return out
        self._evaluate(t, out)
        if self._frames_since_init < self.params.init_frames:
            out.status = FilterStatus.NOT_INITIALISED
        elif age <= self.params.bridging_after_s:
            out.status = FilterStatus.OK
        else:
            out.status = FilterStatus.BRIDGING
        return out

    # -- subclass hooks -------------------------------------------------------------------
    def _fuse(self, t: float, z: np.ndarray, reinit: bool) -> None:  # pragma: no cover
        raise NotImplementedError

    def _evaluate(self, t: float, out: FilterOutput) -> None:  # pragma: no cover
        raise NotImplementedError

    def _enter_stale(self, hold: np.ndarray) -> None:  # pragma: no cover
        """Write the position to hold (the last output) into ``hold``; stop moving."""
        raise NotImplementedError
