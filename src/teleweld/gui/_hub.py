"""The GUI server's state: telemetry in, frames out, footswitch and pen poses back.

:class:`TelemetryHub` takes every telemetry datagram (from an asyncio DatagramProtocol, so
the event loop never blocks on the socket), keeps what a newly opened page needs (the recent
path, the alarms, the last fit and refusal) and fans frames out to one
:class:`~teleweld.gui.ClientChannel` per browser. :class:`FootswitchSender` turns a key
press into ``footswitch`` datagrams; :class:`PoseSwitch` decides which pose source drives
the cell (the synthetic welder relayed through the GUI server, or the browser's pen) and
forwards its ``pose`` datagrams to the service.
"""

from __future__ import annotations

import asyncio
import logging
import math
import socket
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from teleweld.control import InputBox
from teleweld.gui._alarms import AlarmPanel
from teleweld.gui._frames import ClientChannel, FrameDecimator, frame_point
from teleweld.gui._seam import SeamOverview
from teleweld.security import AuthError, SequenceCounter, TokenBucket, is_loopback, unseal
from teleweld.wire import (
    DEFAULT_FOOTSWITCH_PORT,
    DEFAULT_POSE_PORT,
    DEFAULT_TELEMETRY_PORT,
    PAGE_CHANNEL_OFF,
    DropCounter,
    MessageError,
    PageSender,
    decode_pose,
    decode_telemetry,
    encode_footswitch,
    open_telemetry,
    page_socket_path,
    seal_footswitch,
    seal_pose,
)

__all__ = [
    "POSE_SOURCES",
    "FootswitchSender",
    "GuiConfig",
    "PoseSwitch",
    "TelemetryHub",
    "fit_summary",
    "pen_pose",
]

log = logging.getLogger(__name__)

POSE_SOURCES = ("welder-sim", "pen")
"""The pose sources the GUI can switch between."""


@dataclass(frozen=True)
class GuiConfig:
    """Where the GUI server listens and sends, and how it decimates.

    Parameters
    ----------
    host, http_port : str, int
        The web page's address (``http://127.0.0.1:8000`` by default; port 0 picks one).
    telemetry_host, telemetry_port : str, int
        Where telemetry from the service arrives (UDP).
    service_host : str
        The service's host, for ``footswitch`` and ``pose`` datagrams.
    footswitch_port, pose_port : int
        The service's UDP ports.
    relay_port : int or None
        When set, the GUI server also listens there for the synthetic welder's ``pose``
        datagrams and forwards them to ``pose_port`` while the welder is the selected
        source (the demo does this, so that the page can switch to the pen). None: only pen
        poses are sent, straight to the service.
    footswitch_relay_port : int or None
        When set, the GUI server also listens there for the synthetic welder's own
        ``footswitch`` datagrams and forwards them unchanged to ``footswitch_port`` while
        the welder is the selected source (with the pen, only the operator presses).
    initial_source : str
        ``"welder-sim"`` or ``"pen"``.
    switch_gap_s : float
        Silence on the pose stream after a source switch, so that the service sees the
        input lost and takes up the new source relative to where the robot is (no jump).
    frame_rate_hz, point_rate_hz : float
        Browser frames and plotted samples per second (see :class:`FrameDecimator`).
    history_s : float
        How much of the recent path a newly opened page receives.
    max_alarms : int
        How many alarms the server remembers for a newly opened page.
    footswitch_repeats : int
        Copies of each ``footswitch`` datagram (same seq, 20 ms apart), 1-5.
    footswitch_rate_hz, footswitch_burst : float
        The footswitch's own limit (a token bucket): presses per second, and how many may
        come back to back (default 4/s, burst 3: a person presses a few times a second at
        most, a double press 0.3 s apart passes; the camera's 100/s is no footswitch's).
        Presses above it are dropped here, counted, and shown on the page; they never
        reach the service. A HOLD is never dropped (stopping must always work; a repeated
        hold changes nothing).
    page_socket : str
        The service's page channel (``docs/security.md``), over which the page's presses
        and holds go when the service runs on this machine (``service_host`` loopback):
        ``""`` (default) the place ``teleweld serve`` derives from ``footswitch_port``,
        ``"off"`` none, else that absolute path. When it cannot be reached (no service, an
        old one, the channel off), a press goes to ``footswitch_port`` as before.
    box : InputBox
        The input box until telemetry reports one; the pen maps onto it.
    pen_orientation : tuple of 3 floats
        The a, b, c (deg) a pen pose carries.
    access_token : str or None
        When set, the page itself needs ``?token=<access_token>`` (at least 16 characters).
        Required when ``host`` is not loopback: anyone on that network could otherwise
        open the page and press the footswitch.
    allowed_hosts : tuple of str
        Further host names the page may be reached by (besides loopback names and
        ``host``), e.g. the cell PC's name on the network.
    """

    host: str = "127.0.0.1"
    http_port: int = 8000
    telemetry_host: str = "127.0.0.1"
    telemetry_port: int = DEFAULT_TELEMETRY_PORT
    service_host: str = "127.0.0.1"
    footswitch_port: int = DEFAULT_FOOTSWITCH_PORT
    pose_port: int = DEFAULT_POSE_PORT
    relay_port: int | None = None
    footswitch_relay_port: int | None = None
    initial_source: str = "welder-sim"
    switch_gap_s: float = 0.5
    frame_rate_hz: float = 30.0
    point_rate_hz: float = 50.0
    history_s: float = 30.0
    max_alarms: int = 200
    footswitch_repeats: int = 3
    footswitch_rate_hz: float = 4.0
    footswitch_burst: float = 3.0
    page_socket: str = ""
    box: InputBox = field(default_factory=InputBox)
    pen_orientation: tuple[float, float, float] = (0.0, 15.0, 0.0)
    access_token: str | None = None
    allowed_hosts: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("http_port", "telemetry_port", "footswitch_port", "pose_port"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 65535:
                raise ValueError(f"{name} must be an integer in [0, 65535], got {value!r}")
        for name in ("relay_port", "footswitch_relay_port"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int) and 0 <= value <= 65535):
                raise ValueError(f"{name} must be an integer in [0, 65535] or None, got {value!r}")
        if self.initial_source not in POSE_SOURCES:
            raise ValueError(
                f"initial_source must be one of {', '.join(POSE_SOURCES)}, "
                f"got {self.initial_source!r}"
            )
        if not (math.isfinite(self.switch_gap_s) and 0 <= self.switch_gap_s <= 10):
            raise ValueError(f"switch_gap_s must be in [0, 10] s, got {self.switch_gap_s!r}")
        if not (math.isfinite(self.history_s) and 0 < self.history_s <= 600):
            raise ValueError(f"history_s must be in (0, 600] s, got {self.history_s!r}")
        if not 1 <= self.max_alarms <= 10000:
            raise ValueError(f"max_alarms must be in [1, 10000], got {self.max_alarms!r}")
        if not 1 <= self.footswitch_repeats <= 5:
            raise ValueError(
                f"footswitch_repeats must be in [1, 5], got {self.footswitch_repeats!r}"
            )
        if not (
            math.isfinite(self.footswitch_rate_hz) and 0 < self.footswitch_rate_hz <= 20
        ) or not (math.isfinite(self.footswitch_burst) and 1 <= self.footswitch_burst <= 10):
            raise ValueError(
                "footswitch_rate_hz must be in (0, 20] and footswitch_burst in [1, 10], got "
                f"{self.footswitch_rate_hz!r} and {self.footswitch_burst!r}"
            )
        path = self.page_socket
        if not isinstance(path, str) or (
            path not in ("", PAGE_CHANNEL_OFF) and not (path.startswith("/") and len(path) < 100)
        ):
            raise ValueError(f'page_socket must be "", "off" or an absolute path, got {path!r}')
        # the decimator checks the rates
        FrameDecimator(self.frame_rate_hz, self.point_rate_hz)
        if self.access_token is not None and (
            not isinstance(self.access_token, str) or len(self.access_token.strip()) < 16
        ):
            raise ValueError("the GUI access token must be at least 16 characters")
        if not is_loopback(self.host) and self.access_token is None:
            raise ValueError(
                f"--host {self.host} is not loopback: anyone on that network could open the "
                "page and press the footswitch; give --token (or $TELEWELD_GUI_TOKEN), at "
                "least 16 characters"
            )

    def page_path(self) -> Path | None:
        """The service's page channel, or None (off, or the service on another host)."""
        if not is_loopback(self.service_host):
            return None
        return page_socket_path(self.footswitch_port, self.page_socket)

    def allowed_host_names(self) -> tuple[str, ...]:
        """Host names the page answers to; ``("*",)`` for a wildcard bind (with a token)."""
        if self.host in ("0.0.0.0", "::", ""):
            return ("*",)
        return ("127.0.0.1", "localhost", "::1", self.host, *self.allowed_hosts)


def pen_pose(
    u: float, v: float, box: InputBox, orientation: tuple[float, float, float] = (0.0, 15.0, 0.0)
) -> list[float]:
    """The hand pose of a pen at ``(u, v)`` on the page's input-box canvas.

    The canvas shows the box's y-z face as seen by the welder: u runs left to right along
    +y, v runs top to bottom along −z, both in [0, 1] over the box's full extent; x is the
    box's centre depth.

    Parameters
    ----------
    u, v : float
        Position on the canvas as a fraction of its width and height, each in [0, 1].
    box : InputBox
        The input box.
    orientation : tuple of 3 floats
        a, b, c (deg).

    Returns
    -------
    list of 6 floats
        ``[x, y, z, a, b, c]`` with y = y_low + u·size_y and z = z_high − v·size_z.
    """
    for name, value in (("u", u), ("v", v)):
        if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value <= 1):
            raise ValueError(f"{name} must be a number in [0, 1], got {value!r}")
    low, high = box.low, box.high
    y = low[1] + u * (high[1] - low[1])
    z = high[2] - v * (high[2] - low[2])
    return [float(box.center[0]), float(y), float(z), *map(float, orientation)]


def fit_summary(
    details: dict[str, Any], t: float, recent: list[list[Any]] | None = None
) -> dict[str, Any]:
    """The operator's view of a ``fit`` event: mode, period, width, confidence.

    Parameters
    ----------
    details : dict
        The event's ``details`` (the extrapolation model's summary).
    t : float
        When the fit happened.
    recent : list of points, optional
        Recent :func:`frame_point` samples (oldest first). When the details carry no
        ``width_mm``, the width is measured on them: the peak-to-peak lateral extent of the
        commanded y-z path over the last period before ``t``, across the travel direction
        fitted by the extrapolation (its y and z slopes).

    Returns
    -------
    dict
        ``t``, ``method``, ``mode``, ``period_s``, ``width_mm``, ``confidence``, ``fit_ms``
        (None where unknown).
    """
    axes = details.get("axes") if isinstance(details.get("axes"), dict) else {}
    period = details.get("period_s")
    if period is None:
        periods = [a.get("period_s") for a in axes.values() if isinstance(a, dict)]
        period = next((p for p in periods if isinstance(p, int | float)), None)
    width = details.get("width_mm")
    if width is None and period and recent:
        slopes = [axes.get(k, {}).get("slope_mm_per_s") for k in ("y", "z")]
        if all(isinstance(s, int | float) for s in slopes) and math.hypot(*slopes) > 0:
            normal = np.array([-slopes[1], slopes[0]]) / math.hypot(*slopes)
            window = np.array([[p[3], p[4]] for p in recent if t - period <= p[0] <= t])
            if len(window) >= 3:
                lateral = window @ normal
                width = float(lateral.max() - lateral.min())
    return {
        "t": t,
        "method": details.get("method"),
        "mode": details.get("mode"),
        "period_s": period,
        "width_mm": width,
        "confidence": details.get("confidence"),
        "fit_ms": details.get("fit_ms"),
    }


class FootswitchSender:
    """Sends one ``footswitch`` datagram per press (plus repeats with the same seq).

    Parameters
    ----------
    host, port : str, int
        The service's footswitch port.
    repeats : int
        Copies per press, sent 20 ms apart (the service takes a ``(source, seq)`` once).
    key : bytes, optional
        The cell's key: presses are sealed with it (``docs/security.md``).
    rate_hz, burst : float
        The footswitch's limit (see :class:`GuiConfig`); presses above it are dropped and
        counted in :attr:`rate_limited`.
    page : Path, optional
        The service's page channel (:meth:`GuiConfig.page_path`): each press and hold goes
        there (plain: the kernel tells the service who sent it) while it can be reached,
        counted in :attr:`via_page`; else to the UDP port, sealed with ``key``.
    clock : callable
        Monotonic seconds (for the limit).
    """

    def __init__(
        self,
        host: str,
        port: int,
        repeats: int = 3,
        key: bytes | None = None,
        *,
        rate_hz: float = 4.0,
        burst: float = 3.0,
        page: Path | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.address = (host, port)
        self.page = PageSender(page)
        self.via_page = 0
        """Datagrams that went over the page channel (the rest: the UDP port)."""
        self.repeats = repeats
        self.key = key
        self._clock = clock
        self._bucket = TokenBucket(rate_hz, burst, clock())
        self.rate_limited = 0
        """Presses dropped above the footswitch's limit (never sent to the service)."""
        # The service takes each (source, seq) once, for as long as it runs: start from the
        # wall clock in µs (SequenceCounter) so a restarted GUI server never repeats a seq.
        self.seq = SequenceCounter(time.time_ns()).next()
        self.presses = 0
        self.relayed = 0
        self.sent = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    def _send_own(self, page_data: bytes, data: bytes) -> None:
        """One copy of the page's own press: over the page channel if it is there, else UDP."""
        if page_data and self.page.send(page_data):
            self.via_page += 1
            self.sent += 1
            return
        self._send(data)

    def _send(self, data: bytes) -> None:
        try:
            self._sock.sendto(data, self.address)
            self.sent += 1
        except OSError as exc:  # full buffer or nobody listening: never fatal
            log.warning("footswitch datagram to %s:%d not sent: %s", *self.address, exc)

    def press(self, source: str = "gui", action: str = "press", *, own: bool = True) -> int | None:
        """Send a press now (and its repeats later, from a task of a running loop); return its seq.

        ``action="hold"`` asks the service to bring the robot to a standstill instead. A
        press above the footswitch's limit is dropped and counted: None (a hold never is).
        ``own``: the request came from the operator (this user's browser, or one that
        gave the access token): only then may it go over the page channel; otherwise it
        goes to the footswitch port, as any other plain sender's.
        """
        if action != "hold" and not self._bucket.take(self._clock()):
            self.rate_limited += 1
            return None
        self.seq += 1
        self.presses += action == "press"
        data = seal_footswitch(self.key, self.seq, source, action)
        page_data = encode_footswitch(self.seq, source, action) if own else b""
        self._send_own(page_data, data)
        loop = _serving_loop()
        for k in range(1, self.repeats):
            if loop is not None:
                loop.call_later(0.02 * k, self._send_own, page_data, data)
            else:
                self._send_own(page_data, data)
        log.debug("footswitch %s %d from %s", action, self.seq, source)
        return self.seq

    def relay(self, data: bytes) -> None:
        """Forward another sender's ``footswitch`` datagram unchanged (its seq is its own)."""
        self.relayed += 1
        self._send(data)

    def close(self) -> None:
        """Close the sockets."""
        self._sock.close()
        self.page.close()


class PoseSwitch:
    """Forwards the selected pose source to the service, re-numbered and continuous in time.

    Parameters
    ----------
    host, port : str, int
        The service's pose port.
    box : InputBox
        The box the pen maps onto.
    source : str
        The initial source (see :data:`POSE_SOURCES`).
    switch_gap_s : float
        Silence after a switch (see :class:`GuiConfig`).
    orientation : tuple of 3 floats
        The pen's a, b, c.
    clock : callable
        Monotonic clock (s); injectable for tests.
    key : bytes, optional
        The cell's key: forwarded frames are sealed with it, and the welder's datagrams
        relayed here must be sealed with it too (``docs/security.md``).

    Notes
    -----
    The service sees one stream: ``seq`` counts the forwarded frames, and ``t`` is the
    source's own capture time shifted so that the stream's clock runs on from the GUI
    server's monotonic clock at the first frame after every switch (the source's spacing
    between frames, i.e. the camera's jitter, is kept).
    """

    def __init__(
        self,
        host: str,
        port: int,
        box: InputBox,
        source: str = "welder-sim",
        *,
        switch_gap_s: float = 0.5,
        orientation: tuple[float, float, float] = (0.0, 15.0, 0.0),
        clock: Callable[[], float] = time.monotonic,
        key: bytes | None = None,
    ) -> None:
        if source not in POSE_SOURCES:
            raise ValueError(f"source must be one of {', '.join(POSE_SOURCES)}, got {source!r}")
        self.key = key
        self.address = (host, port)
        self.box = box
        self.orientation = orientation
        self.switch_gap_s = switch_gap_s
        self.clock = clock
        self._source = source
        self._silent_until = -math.inf
        self._offset: float | None = None
        self.seq = SequenceCounter(time.time_ns()).next()
        self.forwarded = {name: 0 for name in POSE_SOURCES}
        self.ignored = DropCounter()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)

    @property
    def source(self) -> str:
        """The pose source that drives the cell."""
        return self._source

    def set_source(self, source: str) -> bool:
        """Select a source; return True if it changed (the stream then pauses briefly)."""
        if source not in POSE_SOURCES:
            raise ValueError(f"source must be one of {', '.join(POSE_SOURCES)}, got {source!r}")
        if source == self._source:
            return False
        self._source = source
        self._silent_until = self.clock() + self.switch_gap_s
        self._offset = None
        log.info("pose source switched to %s", source)
        return True

    def _forward(self, t_source: float, pose: list[float], source: str) -> bool:
        now = self.clock()
        if now < self._silent_until:
            self.ignored.dropped["switch-gap"] += 1
            return False
        if self._offset is None:
            self._offset = now - t_source
        self.seq += 1
        data = seal_pose(self.key, self.seq, t_source + self._offset, pose, source)
        try:
            self._sock.sendto(data, self.address)
        except OSError as exc:
            self.ignored.dropped["send-failed"] += 1
            log.debug("pose datagram not sent: %s", exc)
            return False
        # a relayed stream (the synthetic welder, or the webcam tracker with its own
        # "camera" source) counts as the relay's: the counts' keys are POSE_SOURCES
        self.forwarded["pen" if source == "pen" else "welder-sim"] += 1
        return True

    def pen(self, u: float, v: float, t: float) -> list[float] | None:
        """A pen position from the page; forwarded when the pen is the source.

        Parameters
        ----------
        u, v : float
            Canvas position (see :func:`pen_pose`).
        t : float
            The browser's capture time (s, its monotonic clock).

        Returns
        -------
        list of 6 floats or None
            The pose sent, or None when the pen is not the source (or during a switch).
        """
        if not (isinstance(t, int | float) and math.isfinite(t)):
            raise ValueError(f"t must be a finite number, got {t!r}")
        pose = pen_pose(u, v, self.box, self.orientation)
        if self._source != "pen":
            self.ignored.dropped["pen-not-selected"] += 1
            return None
        return pose if self._forward(float(t), pose, "pen") else None

    def relay(self, data: bytes) -> None:
        """A datagram from the synthetic welder; forwarded when the welder is the source."""
        try:
            body = data if self.key is None else unseal(self.key, "pose", data)
            message = decode_pose(body)
        except (MessageError, AuthError) as exc:
            self.ignored.dropped[exc.reason] += 1
            return
        if self._source != "welder-sim":
            self.ignored.dropped["welder-not-selected"] += 1
            return
        self._forward(message.t, list(message.pose), message.source or "welder-sim")

    def close(self) -> None:
        """Close the socket."""
        self._sock.close()


def _addresses_of(host: str) -> frozenset[str]:
    """The IP addresses ``host`` stands for (``localhost``: 127.0.0.1 and ::1)."""
    try:
        infos = socket.getaddrinfo(host, None, type=socket.SOCK_DGRAM)
    except (OSError, UnicodeError):
        log.error("cannot resolve the service host %r: no telemetry will be accepted", host)
        return frozenset()
    found = {str(info[4][0]) for info in infos}
    found |= {a.removeprefix("::ffff:") for a in found}
    return frozenset(found)


class TelemetryHub:
    """Receives telemetry, keeps what a new page needs, fans frames out to the pages.

    The plotted hand is drawn where the robot would be if it followed the hand: the hand
    plus the offset robot − hand (y, z) taken at the first sample with both, and again at
    the first sample after every change to ``resuming`` or after the hand was missing (the
    controller takes up the hand relative to where the robot is then, Eq. 21-22). So while
    tracking the hand's trace lies on the robot's, and while extrapolating it shows the hand
    moving back. The box canvas and the frames' ``hand`` keep the hand's own coordinates.

    Telemetry is taken only from the service's address (``config.service_host``, resolved
    once); a datagram from any other address is counted as ``foreign`` and dropped unread.
    With the cell's key, only telemetry sealed with it is taken (every local process has
    the service's loopback address); a plain or forged datagram is counted as ``short`` or
    ``bad-mac`` and dropped unread.

    Parameters
    ----------
    config : GuiConfig
        Rates, history length, box, the service's host.
    on_message : callable, optional
        Called with every accepted telemetry message (e.g. a recorder); must be quick.
    clock : callable
        Monotonic clock (s) for the telemetry's age.
    key : bytes, optional
        The cell's key (``$TELEWELD_KEY``): telemetry must be sealed with it.
    """

    def __init__(
        self,
        config: GuiConfig,
        *,
        on_message: Callable[[dict[str, Any]], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
        key: bytes | None = None,
    ) -> None:
        self.config = config
        self.key = key
        self.on_message = on_message
        self.clock = clock
        self.service_addresses = _addresses_of(config.service_host)
        """The addresses telemetry is accepted from."""
        self.decimator = FrameDecimator(config.frame_rate_hz, config.point_rate_hz)
        self.counter = DropCounter()
        self.clients: set[ClientChannel] = set()
        self.history: deque[list[Any]] = deque(maxlen=int(config.history_s * config.point_rate_hz))
        self.alarms: deque[dict[str, Any]] = deque(maxlen=config.max_alarms)
        self.panel = AlarmPanel(max_history=config.max_alarms)
        """The operator's alarm list (active rows, acknowledgements, history), shared by pages."""
        self.seam = SeamOverview()
        """The whole seam so far (the page's overview inset)."""
        self.fit: dict[str, Any] | None = None
        self.refusal: dict[str, Any] | None = None
        self.latest: dict[str, Any] | None = None
        self.box = {
            "center": list(config.box.center),
            "size": list(config.box.size),
            "warning_margin_mm": config.box.warning_margin_mm,
        }
        self.frames = 0
        self._last_arrival: float | None = None
        self._link: dict[str, Any] = {}
        self._last_late_alarm = -math.inf
        self._hand_offset: tuple[float, float] | None = None
        self._reanchor = False

    # -- telemetry in -------------------------------------------------------------------------

    def datagram_received(self, data: bytes, addr: Any = None) -> None:
        """Take one telemetry datagram (count and drop it if it breaks the contract).

        ``addr`` is the sender's address as the socket reports it; a sender other than the
        service is counted (``dropped["foreign"]``) and its datagram is not parsed. None
        (a direct call, not from a socket) is taken as the service.
        """
        if addr is not None and (not addr or addr[0] not in self.service_addresses):
            self.counter.dropped["foreign"] += 1
            log.debug(
                "telemetry from %r dropped: not the service (%s)", addr, self.config.service_host
            )
            return
        try:
            message = decode_telemetry(open_telemetry(self.key, data))
        except MessageError as exc:
            self.counter.dropped[exc.reason] += 1
            log.debug("telemetry dropped (%s): %s", exc.reason, exc)
            return
        self.counter.accepted += 1
        self._last_arrival = self.clock()
        message["alarms"] = list(message["alarms"]) + self._link_alarms(message)
        if self.panel.update(message["t"], message["alarms"]):
            self.broadcast(self.alarm_view())
        self._plot_hand(message)
        self.seam.push(message)
        if self.on_message is not None:
            self.on_message(message)
        self._remember(message)
        frame = self.decimator.push(message)
        if frame is not None:
            self.frames += 1
            self.latest = frame
            self.broadcast(frame)

    def _plot_hand(self, message: dict[str, Any]) -> None:
        """Put the hand in the robot's frame into ``message["hand_plot"]`` (see the class)."""
        if any(
            e.get("kind") == "state"
            and isinstance(e.get("details"), dict)
            and e["details"].get("to") == "resuming"
            for e in message["events"]
        ):
            self._reanchor = True
        hand, command = message["hand"], message["command"]
        if hand is None:  # the input is lost: the controller takes it up anew, relative
            self._reanchor = True
            return
        if self._hand_offset is None or (self._reanchor and message["state"] != "extrapolating"):
            self._hand_offset = (command[1] - hand[1], command[2] - hand[2])
            self._reanchor = False
        message["hand_plot"] = [hand[1] + self._hand_offset[0], hand[2] + self._hand_offset[1]]

    def _link_alarms(self, message: dict[str, Any]) -> list[dict[str, Any]]:
        """Alarms for the robot link: late or malformed packets.

        The pose watchdog is the service's own alarm, raised once with its cause.
        """
        link, previous, t = message["link"], self._link, message["t"]
        self._link = link
        out = []
        for key, kind, words in (
            ("late", "late-packets", "late replies"),
            ("malformed", "malformed-packets", "malformed packets"),
        ):
            now, before = link.get(key), previous.get(key)
            if not isinstance(now, int) or not isinstance(before, int) or now <= before:
                continue
            if kind == "late-packets":
                if t - self._last_late_alarm < 1.0:
                    continue
                self._last_late_alarm = t
            out.append({"t": t, "kind": kind, "message": f"{words}: {now} in total"})
        return out

    def _remember(self, message: dict[str, Any]) -> None:
        t = message["t"]
        if not self.history or t >= self.history[-1][0] + 1.0 / self.config.point_rate_hz - 1e-6:
            self.history.append(frame_point(message))
        elif t < self.history[-1][0] - 1.0:
            self.history.clear()
            self.history.append(frame_point(message))
        if isinstance(message["box"], dict):
            self.box = message["box"]
        self.alarms.extend(message["alarms"])
        for event in message["events"]:
            details = event.get("details") if isinstance(event.get("details"), dict) else {}
            if event.get("kind") == "fit":
                self.fit = fit_summary(details, event.get("t", t), list(self.history))
            elif event.get("kind") == "refused":
                self.refusal = {"t": event.get("t", t), "message": event.get("message", "")}

    # -- frames out ---------------------------------------------------------------------------

    def subscribe(self) -> ClientChannel:
        """A mailbox for one more page."""
        channel = ClientChannel(max_points=int(self.config.history_s * self.config.point_rate_hz))
        self.clients.add(channel)
        return channel

    def unsubscribe(self, channel: ClientChannel) -> None:
        """Forget a page's mailbox."""
        channel.closed = True
        self.clients.discard(channel)

    def broadcast(self, message: dict[str, Any]) -> None:
        """Leave a message in every page's mailbox (never waits)."""
        if message.get("type") == "frame":
            message = {**message, "fit": self.fit, "refusal": self.refusal}
            message["seam_extent"] = self.seam.extent_view()
        for channel in list(self.clients):
            channel.offer(message)

    def alarm_view(self) -> dict[str, Any]:
        """The ``alarms`` message: the operator's list as :meth:`AlarmPanel.view` gives it."""
        return {"type": "alarms", **self.panel.view()}

    def acknowledge(self, kind: str | None = None) -> int:
        """Acknowledge an active alarm (all when ``kind`` is None) for every page."""
        changed = self.panel.acknowledge(kind)
        if changed:
            self.broadcast(self.alarm_view())
        return changed

    def telemetry_age_s(self) -> float | None:
        """Seconds since the last accepted telemetry datagram (None before the first)."""
        return None if self._last_arrival is None else self.clock() - self._last_arrival

    def snapshot(self) -> dict[str, Any]:
        """What a newly opened page needs: the box, recent path, alarms, last fit, refusal."""
        return {
            "type": "hello",
            "box": self.box,
            "history": list(self.history),
            "alarms": list(self.alarms),
            "alarm_view": self.panel.view(),
            "fit": self.fit,
            "refusal": self.refusal,
            "latest": self.latest,
            "seam": self.seam.view(),
        }


def _serving_loop() -> asyncio.AbstractEventLoop | None:
    """The running event loop if the caller is one of its tasks (a request handler), else None.

    A loop can be marked running in a thread that never returns to it: Playwright's sync API
    keeps one so in the thread that started it. Repeats scheduled there are never sent.
    """
    try:
        loop = asyncio.get_running_loop()
    except RuntimeError:
        return None
    return loop if asyncio.current_task(loop) is not None else None
