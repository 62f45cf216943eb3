"""``teleweld gui``: the operator page for a running ``teleweld serve``."""

from __future__ import annotations

from typing import Annotated

import typer

from teleweld.cli._app import app, fail

__all__ = ["gui"]


@app.command()
def gui(
    host: Annotated[str, typer.Option(help="Address of the operator page.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port of the operator page.")] = 8000,
    telemetry_port: Annotated[
        int, typer.Option(help="UDP port the service sends telemetry to.")
    ] = 49155,
    service_host: Annotated[str, typer.Option(help="Host of the service.")] = "127.0.0.1",
    footswitch_port: Annotated[int, typer.Option(help="The service's footswitch port.")] = 49154,
    pose_port: Annotated[
        int, typer.Option(help="The service's pose port (for the pen as pose source).")
    ] = 49153,
    token: Annotated[
        str | None,
        typer.Option(
            envvar="TELEWELD_GUI_TOKEN",
            help="Access token (at least 16 characters): the page is then opened as "
            "/?token=…; required for a non-loopback --host, and on loopback too when "
            "$TELEWELD_KEY is set (the GUI then seals the pen and the footswitch).",
            show_default=False,
        ),
    ] = None,
    page_socket: Annotated[
        str,
        typer.Option(
            help="The service's page channel (Unix socket): '' = where serve puts it for "
            "--footswitch-port, 'off' = none (the footswitch port only).",
        ),
    ] = "",
    allowed_host: Annotated[
        list[str] | None,
        typer.Option(help="Another name the page is reached by (repeatable)."),
    ] = None,
) -> None:
    """Serve the operator page for a running service until Ctrl+C.

    Receives the service's telemetry over UDP, sends the footswitch (space bar, the button,
    or a USB footswitch that types a key) and, when the page selects the pen, the pen's
    poses. Ports as in docs/wire-formats.md. Same origin only (docs/security.md): the
    websocket and the API need the page's own origin and the token embedded in it, and
    telemetry is taken only from --service-host. With $TELEWELD_KEY set (a keyed cell: the
    GUI seals what it forwards) it refuses to start without --token, and the websocket and
    every POST also need an Origin header, so a local process without the token cannot
    drive the robot through it. With the service on this machine the page's presses and
    HOLD go over the service's page channel (a Unix socket only this user can write to), so
    no other local process can flood them away or release the page's HOLD.
    """
    import uvicorn

    from teleweld.gui import GuiConfig, create_app

    for name, value in (
        ("--port", port),
        ("--telemetry-port", telemetry_port),
        ("--footswitch-port", footswitch_port),
        ("--pose-port", pose_port),
    ):
        if not 1 <= value <= 65535:
            fail(f"{name} must be in 1..65535, got {value}")
    try:
        config = GuiConfig(
            host=host,
            http_port=port,
            telemetry_port=telemetry_port,
            service_host=service_host,
            footswitch_port=footswitch_port,
            pose_port=pose_port,
            access_token=token,
            page_socket=page_socket,
            allowed_hosts=tuple(allowed_host or ()),
        )
    except ValueError as exc:
        fail(str(exc))
    try:
        page_app = create_app(config)
    except ValueError as exc:  # a keyed GUI without an access token, or a malformed key
        fail(str(exc))
    page = f"http://{host}:{port}/" + ("?token=<your token>" if token else "")
    typer.echo(f"operator page: {page}  (telemetry on udp {telemetry_port})")
    try:
        uvicorn.run(
            page_app,
            host=host,
            port=port,
            log_level="warning",
            proxy_headers=False,  # the client is the connection's peer (teleweld.gui._peer)
        )
    except OSError as exc:
        fail(str(exc))
