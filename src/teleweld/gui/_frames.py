"""From the 250 Hz telemetry stream to about 30 browser frames per second.

:class:`FrameDecimator` folds every telemetry message into the next frame and hands out a
frame when its time has come, on the *service's* clock (the telemetry ``t``), so that the
frame rate does not depend on how fast the GUI server happens to run. Nothing the operator
must see is decimated away: every event and alarm of the folded messages goes into the
frame. :class:`ClientChannel` is one browser's mailbox: a frame that the browser has not
collected yet is merged with the next one instead of queueing, so a slow browser never backs
anything up.
"""

from __future__ import annotations

import asyncio
import math
from collections import deque
from typing import Any

from teleweld.wire import ControlState

STATES = tuple(state.value for state in ControlState)

__all__ = ["STATES", "ClientChannel", "FrameDecimator", "frame_point"]

_LATEST = ("cycle", "t", "state", "hand", "command", "margin_mm", "near_edge", "box", "link")


def frame_point(message: dict[str, Any]) -> list[Any]:
    """One plotted sample: ``[t, hand_y, hand_z, command_y, command_z, state_index]``.

    The hand is ``message["hand_plot"]`` (y, z) when the hub put it there (the hand shifted
    into the robot's frame, see :class:`~teleweld.gui.TelemetryHub`), else the hand's own
    y, z; None when the message has no hand pose. ``state_index`` is the position of the
    state in :data:`teleweld.gui.STATES`.
    """
    hand = message.get("hand_plot")
    if hand is None and message["hand"] is not None:
        hand = message["hand"][1:3]
    command = message["command"]
    return [
        round(message["t"], 4),
        None if hand is None else round(hand[0], 3),
        None if hand is None else round(hand[1], 3),
        round(command[1], 3),
        round(command[2], 3),
        STATES.index(message["state"]),
    ]


def _advance(due: float | None, t: float, period: float) -> float:
    """The next due time after ``t``: on the regular grid, or anew after a gap."""
    following = (t if due is None else due) + period
    return following if following > t else t + period


class FrameDecimator:
    """Decimate telemetry to browser frames, keeping every event and alarm.

    Parameters
    ----------
    frame_rate_hz : float
        Frames per second of telemetry time, in (0, 250].
    point_rate_hz : float
        Plotted samples per second of telemetry time, in [frame_rate_hz, 250]; each frame
        carries the samples since the last frame in ``points``.

    Notes
    -----
    A frame is due when the telemetry time has advanced by at least ``1/frame_rate_hz``
    since the last frame; a point is kept when it has advanced by ``1/point_rate_hz`` since
    the last point. With the service's 4 ms cycle and the default 30 fps, frames alternate
    between 8 and 9 cycles apart (7.5 cycles on average). A telemetry time that runs
    backwards by more than one second (the service restarted) starts the decimation anew.
    """

    def __init__(self, frame_rate_hz: float = 30.0, point_rate_hz: float = 50.0) -> None:
        if not (math.isfinite(frame_rate_hz) and 0 < frame_rate_hz <= 250):
            raise ValueError(f"frame_rate_hz must be in (0, 250], got {frame_rate_hz!r}")
        if not (math.isfinite(point_rate_hz) and frame_rate_hz <= point_rate_hz <= 250):
            raise ValueError(
                f"point_rate_hz must be in [frame_rate_hz={frame_rate_hz:g}, 250], "
                f"got {point_rate_hz!r}"
            )
        self.frame_period = 1.0 / frame_rate_hz
        self.point_period = 1.0 / point_rate_hz
        self._tolerance = 1e-6
        self.reset()

    def reset(self) -> None:
        """Forget everything folded so far."""
        self._next_frame: float | None = None
        self._next_point: float | None = None
        self._last_t: float | None = None
        self._points: list[list[Any]] = []
        self._events: list[dict[str, Any]] = []
        self._alarms: list[dict[str, Any]] = []
        self._folded = 0

    def push(self, message: dict[str, Any]) -> dict[str, Any] | None:
        """Fold one parsed telemetry message; return a frame if one is due, else None.

        Parameters
        ----------
        message : dict
            A message as returned by :func:`teleweld.gui.parse_telemetry`.

        Returns
        -------
        dict or None
            ``{"type": "frame", <the latest message's cycle, t, state, hand, command,
            margin_mm, near_edge, box, link>, "points": [...], "events": [...],
            "alarms": [...], "folded": n}``.
        """
        t = message["t"]
        if self._last_t is not None and t < self._last_t - 1.0:
            self.reset()
        self._last_t = t
        self._folded += 1
        self._events.extend(message["events"])
        self._alarms.extend(message["alarms"])
        if self._next_point is None or t >= self._next_point - self._tolerance:
            self._points.append(frame_point(message))
            self._next_point = _advance(self._next_point, t, self.point_period)
        if self._next_frame is not None and t < self._next_frame - self._tolerance:
            return None
        self._next_frame = _advance(self._next_frame, t, self.frame_period)
        frame: dict[str, Any] = {"type": "frame"}
        frame.update({key: message[key] for key in _LATEST})
        frame["phase"] = message.get("phase", "running")  # start-up is a state, not an alarm
        frame["points"] = self._points
        frame["events"] = self._events
        frame["alarms"] = self._alarms
        frame["folded"] = self._folded
        self._points, self._events, self._alarms, self._folded = [], [], [], 0
        return frame


class ClientChannel:
    """One browser's mailbox: at most one pending frame, merged rather than queued.

    Parameters
    ----------
    max_points : int
        Most plotted samples a merged frame keeps (the newest), >= 1.

    Attributes
    ----------
    merged : int
        How many frames were merged into a later one because the browser was still busy.
    """

    def __init__(self, max_points: int = 1500) -> None:
        if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 1:
            raise ValueError(f"max_points must be an integer >= 1, got {max_points!r}")
        self.max_points = max_points
        self.merged = 0
        self._pending: dict[str, Any] | None = None
        self._extra: deque[dict[str, Any]] = deque(maxlen=64)
        self._ready = asyncio.Event()
        self.closed = False

    def offer(self, frame: dict[str, Any]) -> None:
        """Leave a frame; merge it into the pending one if the browser has not taken that."""
        if frame.get("type") != "frame":
            if frame.get("type") == "alarms":  # a newer alarm list replaces a pending one
                for old in [m for m in self._extra if m.get("type") == "alarms"]:
                    self._extra.remove(old)
            self._extra.append(frame)
            self._ready.set()
            return
        if self._pending is None:
            self._pending = {
                **frame,
                "points": list(frame["points"]),
                "events": list(frame["events"]),
                "alarms": list(frame["alarms"]),
            }
        else:
            self.merged += 1
            pending = self._pending
            points = pending["points"] + frame["points"]
            events = pending["events"] + frame["events"]
            alarms = pending["alarms"] + frame["alarms"]
            folded = pending["folded"] + frame["folded"]
            pending.update(frame)
            pending["points"] = points[-self.max_points :]
            pending["events"] = events
            pending["alarms"] = alarms
            pending["folded"] = folded
        self._ready.set()

    def take(self) -> list[dict[str, Any]]:
        """Everything pending, oldest first (non-frame messages before the frame)."""
        out = list(self._extra)
        self._extra.clear()
        if self._pending is not None:
            self._pending["merged"] = self.merged
            out.append(self._pending)
            self._pending = None
        self._ready.clear()
        return out

    async def next(self) -> list[dict[str, Any]]:
        """Wait until something is pending, then take it."""
        while True:
            await self._ready.wait()
            items = self.take()
            if items:
                return items
