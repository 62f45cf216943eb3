"""The operator page's web server: FastAPI app, UDP endpoints, websocket fan-out.

HTTP: ``/`` (the page), ``/static/…`` (its files, uPlot vendored), ``/api/status``,
``/api/snapshot``, ``POST /api/footswitch``, ``POST /api/hold`` (the robot to a standstill
until the next press), ``POST /api/source``, ``POST /api/alarms/ack`` (``{"kind": …}``, or
all active alarms without a kind). Same origin only
(:mod:`teleweld.gui._guard`): every request's Host must be this server's; ``/ws`` and
``/api/`` need the page token embedded in the served page and this server's Origin; a POST
must be JSON. With ``$TELEWELD_KEY`` set (the GUI seals what it forwards) the page needs the
access token even on loopback, and ``/ws`` and every POST need an Origin header. The
page's presses and holds go over the service's page channel when the request is the
operator's (a client running as this user, or any request when an access token is set),
else to the footswitch port (``docs/security.md``).
Websocket ``/ws``: the server sends ``hello`` (snapshot, with ``seam``: the whole seam so
far, coarse, and its exact extent) once, then ``frame`` (about 30 per second, each with
``seam_extent``), ``status`` (twice a second), ``alarms`` (the operator's alarm list,
whenever it changes) and ``footswitch`` (an echo of each press); the page sends
``{"type": "footswitch"}``, ``{"type": "hold"}``, ``{"type": "ack", "kind": …}``,
``{"type": "pen", "u", "v", "t"}`` and ``{"type": "source", "source": "pen" | "welder-sim"}``.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import secrets
import socket
import threading
import time
from collections import Counter
from collections.abc import AsyncIterator, Callable
from pathlib import Path
from typing import Any

from fastapi import Body, FastAPI, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.requests import HTTPConnection

from teleweld.gui._camera import CameraFeed, add_camera_routes
from teleweld.gui._guard import PageGuard
from teleweld.gui._hub import (
    POSE_SOURCES,
    FootswitchSender,
    GuiConfig,
    PoseSwitch,
    TelemetryHub,
)
from teleweld.gui._peer import same_user
from teleweld.gui._record import bind_udp
from teleweld.security import key_from_environment
from teleweld.session import STATE_COLOURS
from teleweld.wire import AlarmKind

__all__ = ["STATIC_DIR", "GuiServer", "create_app"]

_FORWARDED_HEADERS = ("x-forwarded-for", "forwarded")
"""Headers that name another client than the connection's peer (never the operator's)."""

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).parent / "static"
"""The page's files (index.html, app.js, style.css, vendor/uPlot)."""

_KEYED_NEEDS_TOKEN = (
    "$TELEWELD_KEY is set, so the GUI seals the pen's poses and the footswitch with the "
    "cell's key: it needs an access token (--token or $TELEWELD_GUI_TOKEN) even on "
    "loopback, or any local process could read the page and drive the robot"
)
"""Why :func:`create_app` refuses a keyed GUI without an access token."""


class _Udp(asyncio.DatagramProtocol):
    def __init__(self, handler: Callable[[bytes, Any], None]) -> None:
        self.handler = handler

    def datagram_received(self, data: bytes, addr: Any) -> None:
        try:
            self.handler(data, addr)
        except Exception:  # one bad datagram must never stop the receiver
            log.exception("datagram handler failed")


def _udp_socket(host: str, port: int) -> socket.socket:
    """A bound, non-blocking UDP socket with room for bursts (1 MiB receive buffer)."""
    sock = bind_udp(host, port, "is another GUI server running? Stop it or choose another port")
    sock.setblocking(False)
    return sock


def create_app(
    config: GuiConfig | None = None,
    *,
    on_message: Callable[[dict[str, Any]], None] | None = None,
    camera: CameraFeed | None = None,
) -> FastAPI:
    """Build the GUI server's app; its lifespan opens and closes the UDP endpoints.

    Parameters
    ----------
    config : GuiConfig, optional
        Addresses and rates; the defaults of docs/wire-formats.md.
    on_message : callable, optional
        Called with every accepted telemetry message (in the event loop; must be quick).
    camera : CameraFeed, optional
        The tracker's camera view (``teleweld demo --input webcam``): the page then shows
        it beside the input box (:mod:`teleweld.gui._camera`).

    Raises
    ------
    ValueError
        ``$TELEWELD_KEY`` is set (the GUI seals what it forwards) but ``config`` has no
        access token (one line saying so).

    Returns
    -------
    FastAPI
        ``app.state.hub`` (:class:`TelemetryHub`), ``app.state.footswitch``
        (:class:`FootswitchSender`), ``app.state.poses`` (:class:`PoseSwitch`); after start-up
        ``app.state.telemetry_address``, ``app.state.relay_address`` and
        ``app.state.footswitch_relay_address`` hold the bound UDP addresses (useful with
        port 0). ``app.state.page_token`` is this start's page token (``/ws?token=`` and
        the ``X-Teleweld-Token`` header); ``app.state.refused`` counts the requests the
        same-origin guard refused, by reason.
    """
    config = config if config is not None else GuiConfig()
    key = key_from_environment()  # the cell's key ($TELEWELD_KEY) seals what the page sends
    hub = TelemetryHub(config, on_message=on_message, key=key)  # and what the service sends
    if key is not None and config.access_token is None:
        raise ValueError(_KEYED_NEEDS_TOKEN)
    footswitch = _footswitch_sender(config, key)
    poses = PoseSwitch(
        config.service_host,
        config.pose_port,
        config.box,
        config.initial_source,
        switch_gap_s=config.switch_gap_s,
        orientation=config.pen_orientation,
        key=key,
    )

    def status() -> dict[str, Any]:
        age = hub.telemetry_age_s()
        return {
            "type": "status",
            "telemetry_age_s": age,
            "telemetry": hub.counter.as_dict(),
            "frames": hub.frames,
            "clients": len(hub.clients),
            "pose_source": poses.source,
            "pose_relay": config.relay_port is not None,
            "pen_forwarded": poses.forwarded["pen"],
            "welder_forwarded": poses.forwarded["welder-sim"],
            "footswitch_presses": footswitch.presses,
            "footswitch_relayed": footswitch.relayed,
            "footswitch_rate_limited": footswitch.rate_limited,
            "footswitch_via_page": footswitch.via_page,
            "refused_requests": dict(refused),
        }

    def press(source: str = "gui", action: str = "press", own: bool = True) -> int | None:
        limited = footswitch.rate_limited
        seq = footswitch.press(source, action, own=own)
        if seq is None:  # above the footswitch's limit: dropped; the page shows the count
            if limited == 0 or footswitch.rate_limited % 10 == 1:
                hub.broadcast(status())
            return None
        hub.broadcast({"type": "footswitch", "seq": seq, "source": source, "action": action})
        return seq

    def select(source: str) -> None:
        if poses.set_source(source):
            hub.broadcast(status())

    lifespan = _lifespan(config, hub, footswitch, poses, status)
    page_token = secrets.token_urlsafe(32)
    refused: Counter[str] = Counter()
    page = (STATIC_DIR / "index.html").read_text(encoding="utf-8")
    page = page.replace("<head>", f'<head>\n<meta name="teleweld-token" content="{page_token}">', 1)
    app = FastAPI(title="teleweld operator GUI", lifespan=lifespan)
    app.add_middleware(
        PageGuard,
        page_token=page_token,
        allowed_hosts=config.allowed_host_names(),
        access_token=config.access_token,
        refused=refused,
        require_origin=key is not None,
    )
    app.state.page_token = page_token
    app.state.refused = refused
    app.state.hub = hub
    app.state.footswitch = footswitch
    app.state.poses = poses
    app.state.config = config
    app.state.relay_address = None
    app.state.report_dir = None
    app.state.report_files = ()
    app.state.footswitch_relay_address = None
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    if camera is not None:  # the webcam demo's camera view (gui/_camera.py)
        page = page.replace("<head>", '<head>\n<meta name="teleweld-camera" content="on">', 1)
        add_camera_routes(app, camera)
    app.state.camera = camera
    _add_routes(app, page, status, press, select)
    return app


def _footswitch_sender(config: GuiConfig, key: bytes | None) -> FootswitchSender:
    """The page's footswitch: over the page channel, else sealed with ``key``; its limit."""
    return FootswitchSender(
        config.service_host,
        config.footswitch_port,
        config.footswitch_repeats,
        key=key,
        rate_hz=config.footswitch_rate_hz,
        burst=config.footswitch_burst,
        page=config.page_path(),
    )


def _lifespan(
    config: GuiConfig,
    hub: TelemetryHub,
    footswitch: FootswitchSender,
    poses: PoseSwitch,
    status: Callable[[], dict[str, Any]],
) -> Callable[[FastAPI], contextlib.AbstractAsyncContextManager[None]]:
    """The app's lifespan: open the UDP endpoints and the status ticker, close them after."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        loop = asyncio.get_running_loop()
        transports = []
        transport, _ = await loop.create_datagram_endpoint(
            lambda: _Udp(hub.datagram_received),
            sock=_udp_socket(config.telemetry_host, config.telemetry_port),
        )
        transports.append(transport)
        app.state.telemetry_address = transport.get_extra_info("sockname")
        if config.relay_port is not None:
            relay, _ = await loop.create_datagram_endpoint(
                lambda: _Udp(lambda data, addr: poses.relay(data)),
                sock=_udp_socket(config.telemetry_host, config.relay_port),
            )
            transports.append(relay)
            app.state.relay_address = relay.get_extra_info("sockname")
        if config.footswitch_relay_port is not None:

            def relay_press(data: bytes, addr: Any) -> None:
                if poses.source == "welder-sim":
                    footswitch.relay(data)

            foot, _ = await loop.create_datagram_endpoint(
                lambda: _Udp(relay_press),
                sock=_udp_socket(config.telemetry_host, config.footswitch_relay_port),
            )
            transports.append(foot)
            app.state.footswitch_relay_address = foot.get_extra_info("sockname")

        async def tick() -> None:
            while True:
                await asyncio.sleep(0.5)
                hub.broadcast(status())

        ticker = asyncio.create_task(tick())
        log.info("GUI server: telemetry on udp %s:%d", *app.state.telemetry_address[:2])
        try:
            yield
        finally:
            ticker.cancel()
            for t in transports:
                t.close()
            footswitch.close()
            poses.close()

    return lifespan


def _add_routes(
    app: FastAPI,
    page: str,
    status: Callable[[], dict[str, Any]],
    press: Callable[..., int],
    select: Callable[[str], None],
) -> None:
    """The page, the JSON API and the websocket (see the module docstring)."""
    hub: TelemetryHub = app.state.hub
    poses: PoseSwitch = app.state.poses
    config: GuiConfig = app.state.config

    @app.get("/")
    async def index() -> HTMLResponse:
        return HTMLResponse(page, headers={"Cache-Control": "no-store"})

    @app.get("/report/{name}")
    async def report_file(name: str) -> FileResponse:
        # only the files the last report announced, and only on a page without an access
        # token (a page on the network would hand them to anyone who reaches the port)
        folder: Path | None = app.state.report_dir
        if folder is None or name not in app.state.report_files or config.access_token:
            raise HTTPException(status_code=404, detail=f"no report file {name!r}")
        return FileResponse(folder / name, headers={"Cache-Control": "no-store"})

    @app.get("/api/status")
    async def api_status() -> dict[str, Any]:
        return status()

    @app.get("/api/snapshot")
    async def api_snapshot() -> dict[str, Any]:
        return {**hub.snapshot(), **_page_config(config, poses)}

    def operator(request: HTTPConnection) -> bool:
        """Whether a request is the operator's (page channel) or anyone's (footswitch port).

        With an access token every request that got here gave it; without one (a keyless
        loopback page, whose page token ``GET /`` hands to anyone) only a client running as
        this user is (``teleweld.gui._peer``), and never one that names another client
        (``X-Forwarded-For``, ``Forwarded``): a server that believes those headers (uvicorn
        does by default from 127.0.0.1) puts the named address in ``request.client``, and
        another user could name the GUI server's own end of its connection, or the
        operator's browser's, and pass as this user.
        """
        if config.access_token is not None:
            return True
        if any(name in request.headers for name in _FORWARDED_HEADERS):
            return False
        client, server = request.client, request.scope.get("server")
        return same_user(
            None if client is None else (client.host, client.port),
            None if server is None else (str(server[0]), int(server[1])),
        )

    @app.post("/api/footswitch")
    async def api_footswitch(request: Request) -> dict[str, Any]:
        return {"seq": press("gui", own=operator(request))}

    @app.post("/api/hold")
    async def api_hold(request: Request) -> dict[str, Any]:
        return {"seq": press("gui", "hold", own=operator(request))}

    @app.post("/api/alarms/ack")
    async def api_ack(kind: str | None = Body(None, embed=True)) -> dict[str, Any]:
        return {"acknowledged": hub.acknowledge(_alarm_kind(kind))}

    @app.post("/api/source")
    async def api_source(source: str = Body(..., embed=True)) -> dict[str, Any]:
        if source not in POSE_SOURCES:
            raise HTTPException(
                status_code=422,
                detail=f"source must be one of {', '.join(POSE_SOURCES)}, got {source!r}",
            )
        select(source)
        return {"pose_source": poses.source}

    @app.websocket("/ws")
    async def websocket(ws: WebSocket) -> None:
        await ws.accept()
        own = operator(ws)
        channel = hub.subscribe()
        try:
            await ws.send_json({**hub.snapshot(), **_page_config(config, poses)})

            async def send() -> None:
                while True:
                    for message in await channel.next():
                        await ws.send_json(message)

            sender = asyncio.create_task(send())
            try:
                while True:
                    message = await ws.receive_json()
                    _handle(message, functools.partial(press, own=own), select, poses, hub)
            finally:
                sender.cancel()
        except WebSocketDisconnect:
            pass
        finally:
            hub.unsubscribe(channel)

    @app.exception_handler(ValueError)
    async def _bad_value(request: Any, exc: ValueError) -> JSONResponse:
        return JSONResponse(status_code=422, content={"detail": str(exc)})


def _page_config(config: GuiConfig, poses: PoseSwitch) -> dict[str, Any]:
    return {
        "state_colours": STATE_COLOURS,
        "pose_source": poses.source,
        "pose_sources": list(POSE_SOURCES),
        "pose_relay": config.relay_port is not None,
        "frame_rate_hz": config.frame_rate_hz,
        "history_s": config.history_s,
    }


def _alarm_kind(kind: Any) -> str | None:
    """An alarm kind to acknowledge (None: all), or ValueError naming the bad value."""
    if kind is None or kind in _ALARM_KINDS:
        return kind
    raise ValueError(
        f"kind must be an alarm kind ({', '.join(sorted(_ALARM_KINDS))}), got {kind!r}"
    )


_ALARM_KINDS = frozenset(kind.value for kind in AlarmKind)


def _handle(
    message: Any,
    press: Callable[..., int],
    select: Callable[[str], None],
    poses: PoseSwitch,
    hub: TelemetryHub,
) -> None:
    """One message from a page; a malformed one is logged and ignored."""
    if not isinstance(message, dict):
        log.debug("ignored websocket message %r", message)
        return
    kind = message.get("type")
    try:
        if kind == "footswitch":
            press("gui")
        elif kind == "pen":
            poses.pen(message.get("u"), message.get("v"), message.get("t"))
        elif kind == "source":
            select(message.get("source"))
        elif kind == "hold":
            press("gui", "hold")
        elif kind == "ack":
            hub.acknowledge(_alarm_kind(message.get("kind")))
        else:
            log.debug("ignored websocket message of type %r", kind)
    except (TypeError, ValueError) as exc:
        log.debug("ignored websocket message %r: %s", message, exc)


class GuiServer:
    """The GUI server on a background thread (uvicorn), for the demo and the tests.

    Parameters
    ----------
    config : GuiConfig
        Addresses and rates.
    on_message, camera : optional
        See :func:`create_app`.
    """

    def __init__(
        self,
        config: GuiConfig | None = None,
        *,
        on_message: Callable[[dict[str, Any]], None] | None = None,
        camera: CameraFeed | None = None,
    ) -> None:
        import uvicorn
        from uvicorn.config import WS_PROTOCOLS

        self.config = config if config is not None else GuiConfig()
        self.app = create_app(self.config, on_message=on_message, camera=camera)
        self._server = uvicorn.Server(
            uvicorn.Config(
                self.app,
                host=self.config.host,
                port=self.config.http_port,
                log_level="warning",
                proxy_headers=False,  # request.client is the connection's peer (_peer)
                lifespan="on",
                ws="websockets-sansio" if "websockets-sansio" in WS_PROTOCOLS else "auto",
            )
        )
        self._thread = threading.Thread(target=self._server.run, name="teleweld-gui", daemon=True)

    @property
    def url(self) -> str:
        """The page's address (with the bound port)."""
        servers = getattr(self._server, "servers", None) or []
        port = self.config.http_port
        for server in servers:
            for sock in server.sockets:
                port = sock.getsockname()[1]
        return f"http://{self.config.host}:{port}/"

    def start(self, timeout_s: float = 10.0) -> GuiServer:
        """Start serving; return when the page and the UDP endpoints are up."""
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if not self._thread.is_alive():
                raise RuntimeError(
                    f"the GUI server did not start on {self.config.host}:{self.config.http_port}"
                    " (is the port in use? choose another with --gui-port)"
                )
            if time.monotonic() > deadline:
                raise RuntimeError(f"the GUI server did not start within {timeout_s:g} s")
            time.sleep(0.02)
        return self

    def announce_report(
        self, folder: Path, files: tuple[str, ...], incomplete: str | None = None
    ) -> None:
        """Tell every page that the session ended and where its report is (links to it).

        The files (names in ``folder``) are served at ``/report/<name>`` from now on.
        """
        state = self.app.state
        state.report_dir, state.report_files = Path(folder), tuple(files)
        state.hub.broadcast(
            {
                "type": "ended",
                "folder": str(folder),
                "files": list(files),
                "links": not self.config.access_token,
                "incomplete": incomplete,
            }
        )

    def stop(self) -> None:
        """Stop serving and wait for the thread."""
        self._server.should_exit = True
        self._thread.join(timeout=10.0)

    def __enter__(self) -> GuiServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
