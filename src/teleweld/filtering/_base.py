"""What every input filter shares: frame checks, counters, status and the stale hold."""

from __future__ import annotations

import logging
import math
from typing import Protocol, runtime_checkable

import numpy as np

from teleweld.filtering._params import (
    ANGLE_AXES,
    N_AXES,
    FilterCounters,
    FilterOutput,
    FilterParams,
    FilterStatus,
    RejectReason,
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
    ``reinit`` True for the first frame, the first frame after a stale period or a longer
    interval, and the frame after ``gate_reinit_frames`` innovation rejects in a row.
    ``_innovation_ok(t, z)`` is asked about every frame that would continue the estimate,
    immediately before its ``_fuse(t, z, False)`` (so it may leave its prediction for it).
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
        self.counters = FilterCounters()
        """Frames accepted, refused per reason, re-initialisations (updated in place)."""
        margin = params.gate_margin_mm
        self._gate_low = np.asarray(params.gate_low_mm, dtype=float) - margin
        self._gate_high = np.asarray(params.gate_high_mm, dtype=float) + margin
        self._t_frame = -math.inf  # newest accepted frame time
        self._last_z = np.zeros(N_AXES)
        self._frames_since_init = 0
        self._started = False
        self._stale = False  # the last step was stale; the next frame re-initialises
        self._t_step = -math.inf
        self._hold = np.zeros(N_AXES)  # position held while stale
        self._z = np.zeros(N_AXES)  # scratch

    # -- counters (the names before FilterCounters existed) ---------------------------------
    @property
    def n_accepted(self) -> int:
        """Frames used (``counters.accepted``)."""
        return self.counters.accepted

    @property
    def n_rejected_nonfinite(self) -> int:
        """Frames with a NaN or infinite time or value (``counters.rejected_nonfinite``)."""
        return self.counters.rejected_nonfinite

    @property
    def n_rejected_out_of_order(self) -> int:
        """Frames not after the newest accepted one (``counters.rejected_out_of_order``)."""
        return self.counters.rejected_out_of_order

    @property
    def n_reinitialised(self) -> int:
        """Starts from a single frame (``counters.reinitialised``)."""
        return self.counters.reinitialised

    # -- frames ---------------------------------------------------------------------------
    def _refusal(self, t: float, z: np.ndarray) -> RejectReason | None:
        """The reason to refuse a frame before any model sees it, or None."""
        if not (math.isfinite(t) and np.isfinite(z).all()):
            return RejectReason.NONFINITE
        if (
            (z[:3] < self._gate_low).any()
            or (z[:3] > self._gate_high).any()
            or (np.abs(z[ANGLE_AXES]) > self.params.gate_angle_limit_deg).any()
        ):
            return RejectReason.MAGNITUDE
        if t <= self._t_frame:
            return RejectReason.OUT_OF_ORDER
        if self._t_step > -math.inf and t - self._t_step > self.params.max_dropout_s:
            return RejectReason.FUTURE
        return None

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
            True if the frame was used. Refused and counted (``counters``, one counter per
            :class:`RejectReason`): a NaN or infinite time or value; a position outside the
            gate box plus margin or an angle beyond ``gate_angle_limit_deg`` (magnitude
            gate); a time not after the newest accepted frame's (out of order or
            duplicate); a time more than ``max_dropout_s`` after the newest cycle's
            (future); a frame that fails the χ² innovation test (:class:`PoseFilter` only),
            unless it is the first after ``gate_reinit_frames`` consecutive such refusals,
            which re-initialises the filter on it. The first frame, the first after a cycle
            reported ``stale`` and a frame more than ``max_dropout_s`` after the previous
            one re-initialise the filter (``counters.reinitialised``).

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
        counters = self.counters
        reason = self._refusal(t, z)
        if reason is not None:
            counters.count_reject(reason)
            _log.debug("frame at t=%r rejected: %s", t, reason.value)
            return False
        # Re-initialise when a cycle has reported stale, or when the interval itself exceeds
        # the dropout limit: a longer interval that no cycle saw as stale was bridged, and the
        # model's prediction over it is still valid.
        reinit = (not self._started) or self._stale or t - self._t_frame > self.params.max_dropout_s
        zz = self._z
        zz[:] = z
        if self.params.wrap_angles and self._started:
            d = zz[ANGLE_AXES] - self._last_z[ANGLE_AXES]
            zz[ANGLE_AXES] = self._last_z[ANGLE_AXES] + (d + 180.0) % 360.0 - 180.0
        if not reinit and not self._innovation_ok(t, zz):
            if counters.consecutive_rejects < self.params.gate_reinit_frames:
                counters.consecutive_rejects += 1
                counters.rejected_innovation += 1
                _log.debug("frame at t=%.6f s rejected: innovation gate", t)
                return False
            reinit = True
            counters.reinit_after_rejects += 1
            _log.warning(
                "%d frames in a row failed the innovation gate: re-initialising on the frame "
                "at t=%.6f s",
                counters.consecutive_rejects,
                t,
            )
        counters.consecutive_rejects = 0
        if reinit:
            counters.reinitialised += 1
            self._frames_since_init = 0
            if self._started:
                _log.info("re-initialising on the frame at t=%.6f s", t)
        self._fuse(t, zz, reinit)
        self._started = True
        self._stale = False
        self._t_frame = t
        self._last_z[:] = zz
        self._frames_since_init += 1
        counters.accepted += 1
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
        out.counters = self.counters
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
        if age < -self.params.max_dropout_s and not self._stale:
            # frames pushed before the first cycle, stamped later than it: nothing to
            # predict from; hold, and let the next frame after this cycle start afresh
            _log.warning("newest frame %.3f s after the cycle at t=%.6f s: stale", -age, t)
            self._t_frame = -math.inf
        if self._stale or not -self.params.max_dropout_s <= age <= self.params.max_dropout_s:
            if not self._stale:
                if age > 0:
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
    def _innovation_ok(self, t: float, z: np.ndarray) -> bool:
        """Whether a frame that continues the estimate passes the model's outlier test."""
        return True

    def _fuse(self, t: float, z: np.ndarray, reinit: bool) -> None:  # pragma: no cover
        raise NotImplementedError

    def _evaluate(self, t: float, out: FilterOutput) -> None:  # pragma: no cover
        raise NotImplementedError

    def _enter_stale(self, hold: np.ndarray) -> None:  # pragma: no cover
        """Write the position to hold (the last output) into ``hold``; stop moving."""
        raise NotImplementedError
