"""Which recorded inputs each logged robot cycle took in: what a replay feeds, cycle by cycle."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleweld.sessionlog._reader import SessionLog

__all__ = ["CycleInputs", "inputs_per_cycle"]


@dataclass(frozen=True)
class CycleInputs:
    """The frames and presses of each logged cycle, as index ranges into the log's arrays.

    Cycle row ``i`` (of :attr:`SessionLog.cycles`) took in ``log.frames`` rows
    :meth:`frames` ``(i)`` and ``log.presses`` rows :meth:`presses` ``(i)``; inputs that
    arrived before the first logged cycle go to the first one.

    Attributes
    ----------
    frame_end, press_end : ndarray of int64, shape (N,)
        One past the last frame / press of each cycle row.
    by : str
        ``"cycle"`` when every input names the cycle that took it in (exact), else
        ``"arrival"``: the inputs that arrived up to and including each cycle's time.
    unused_frames, unused_presses : int
        Inputs after the last logged cycle (a replay of this log never sees them).
    """

    frame_end: np.ndarray
    press_end: np.ndarray
    by: str
    unused_frames: int
    unused_presses: int

    def frames(self, i: int) -> slice:
        """Rows of ``log.frames`` that cycle row ``i`` took in."""
        return slice(int(self.frame_end[i - 1]) if i else 0, int(self.frame_end[i]))

    def presses(self, i: int) -> slice:
        """Rows of ``log.presses`` that cycle row ``i`` took in."""
        return slice(int(self.press_end[i - 1]) if i else 0, int(self.press_end[i]))


def _ends(
    cycle_numbers: np.ndarray, cycle_t: np.ndarray, taken_by: np.ndarray, arrival: np.ndarray
) -> tuple[np.ndarray, bool]:
    if taken_by.size and np.all(taken_by >= 0) and np.all(np.diff(taken_by) >= 0):
        return np.searchsorted(taken_by, cycle_numbers, side="right"), True
    ns = np.round(arrival * 1e9).astype(np.int64)
    return np.searchsorted(ns, np.round(cycle_t * 1e9).astype(np.int64), side="right"), False


def inputs_per_cycle(log: SessionLog) -> CycleInputs:
    """Assign every recorded frame and press to the logged cycle that took it in.

    Parameters
    ----------
    log : SessionLog
        A log read by :func:`read_session`.

    Returns
    -------
    CycleInputs
        Index ranges per cycle row; exact (``by="cycle"``) when the writer was given the
        cycle of every input, by arrival time otherwise.
    """
    c = log.cycles
    frame_end, frames_exact = _ends(c.cycle, c.t, log.frames.cycle, log.frames.t)
    press_end, presses_exact = _ends(c.cycle, c.t, log.presses.cycle, log.presses.t)
    exact = (frames_exact or log.frames.t.size == 0) and (presses_exact or log.presses.t.size == 0)
    return CycleInputs(
        frame_end=frame_end.astype(np.int64),
        press_end=press_end.astype(np.int64),
        by="cycle" if exact else "arrival",
        unused_frames=int(log.frames.t.size - (frame_end[-1] if frame_end.size else 0)),
        unused_presses=int(log.presses.t.size - (press_end[-1] if press_end.size else 0)),
    )
