"""Pose frames onto the cell's clock: arrival time, de-jittered by the sender's clock."""

from __future__ import annotations

import math

__all__ = ["FrameClock"]


class FrameClock:
    """Puts pose frames on the service's clock: arrival time, de-jittered by the sender's.

    A frame is read when the loop drains the socket, up to one cycle after it arrived,
    so its read time alone jitters by 4 ms. The sender's capture time ``t`` is exact in
    spacing but on another clock. The frame time is ``t + offset`` with ``offset`` the
    smallest ``read − t`` seen so far, allowed to creep up by ``drift`` per second of
    sender time (clock-rate difference), and reset when the sender's clock goes backwards
    or jumps by more than ``resync_s``. So a frame's time is never later than its read time
    and its spacing is the sender's.

    Parameters
    ----------
    drift : float
        Allowed clock-rate difference (s/s), default 1e-4.
    resync_s : float
        A sender-time gap after which the offset is measured afresh (s).
    """

    def __init__(self, drift: float = 1e-4, resync_s: float = 1.0) -> None:
        self.drift = drift
        self.resync_s = resync_s
        self.offset: float | None = None
        self._last = -math.inf
        self.resyncs = 0

    def map(self, t_sender: float, read: float) -> float:
        """The service time of a frame captured at ``t_sender`` and read at ``read``."""
        gap = t_sender - self._last
        measured = read - t_sender
        if self.offset is None or gap <= 0.0 or gap > self.resync_s:
            if self.offset is not None:
                self.resyncs += 1
            self.offset = measured
        else:
            self.offset = min(self.offset + self.drift * gap, measured)
        self._last = t_sender
        return t_sender + self.offset
