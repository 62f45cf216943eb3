"""Run any input filter over recorded frames, as the real-time loop would."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleweld.filtering._base import FrameFilter
from teleweld.filtering._params import N_AXES, FilterOutput

__all__ = ["FilterRun", "run_filter"]


@dataclass(frozen=True)
class FilterRun:
    """The outputs of a filter over a sequence of cycles.

    Attributes
    ----------
    t : ndarray, shape (M,)
        Cycle times, s.
    position, velocity, acceleration : ndarray, shape (M, 6)
        The per-cycle outputs.
    status : ndarray of str, shape (M,)
        The :class:`FilterStatus` value of each cycle (``run.status == "ok"`` works).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    status: np.ndarray


def run_filter(
    filter: FrameFilter,
    frame_t: np.ndarray,
    frame_poses: np.ndarray,
    cycle_t: np.ndarray,
    *,
    latency_s: float = 0.0,
) -> FilterRun:
    """Feed recorded frames to a filter and step it at the given cycle times.

    Before the cycle at time ``cycle_t[j]`` every not yet pushed frame, in array order, with
    ``frame_t[i] + latency_s <= cycle_t[j]`` is pushed; a frame with a non-finite time is
    pushed as soon as it is reached (the filter rejects and counts it). Frames are never
    reordered, so out-of-order frames reach the filter as they would live.

    Parameters
    ----------
    filter : FrameFilter
        A fresh :class:`PoseFilter`, :class:`HoldLastFrame`, :class:`LinearInterpolationLate`
        or anything with ``push_frame`` and ``step``; it is advanced in place.
    frame_t : array_like, shape (N,)
        Frame capture times, s.
    frame_poses : array_like, shape (N, 6)
        Frame poses (NaN allowed: such frames are rejected by the filter).
    cycle_t : array_like, shape (M,)
        Cycle times, s, strictly increasing.
    latency_s : float
        Delivery delay of each frame after its capture time, s, >= 0.

    Returns
    -------
    FilterRun
        Position, velocity, acceleration and status per cycle.
    """
    if not (hasattr(filter, "push_frame") and hasattr(filter, "step")):
        raise ValueError(
            f"filter must have push_frame(t, pose) and step(t), got {type(filter).__name__}"
        )
    ft = np.asarray(frame_t, dtype=float)
    fp = np.asarray(frame_poses, dtype=float)
    ct = np.asarray(cycle_t, dtype=float)
    if ft.ndim != 1:
        raise ValueError(f"frame_t must have shape (N,), got {ft.shape}")
    if fp.shape != (ft.shape[0], N_AXES):
        raise ValueError(f"frame_poses must have shape ({ft.shape[0]}, 6), got {fp.shape}")
    if ct.ndim != 1 or ct.size == 0:
        raise ValueError(f"cycle_t must be a non-empty array of shape (M,), got {ct.shape}")
    if not np.isfinite(ct).all() or (ct.size > 1 and np.any(np.diff(ct) <= 0.0)):
        raise ValueError("cycle_t must be finite and strictly increasing")
    latency_s = float(latency_s)
    if not (math.isfinite(latency_s) and latency_s >= 0.0):
        raise ValueError(f"latency_s must be a finite number >= 0 s, got {latency_s!r}")
    m = ct.size
    pos = np.empty((m, N_AXES))
    vel = np.empty((m, N_AXES))
    acc = np.empty((m, N_AXES))
    status = np.empty(m, dtype="<U16")
    out = FilterOutput()
    i, n = 0, ft.size
    for j in range(m):
        tj = ct[j]
        while i < n and (not math.isfinite(ft[i]) or ft[i] + latency_s <= tj):
            filter.push_frame(ft[i], fp[i])
            i += 1
        filter.step(tj, out)
        pos[j] = out.position
        vel[j] = out.velocity
        acc[j] = out.acceleration
        status[j] = out.status
    return FilterRun(t=ct.copy(), position=pos, velocity=vel, acceleration=acc, status=status)
