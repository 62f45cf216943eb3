"""``teleweld serve``: the cell's real-time service (RSI to the robot, poses in, telemetry out)."""

from __future__ import annotations

import dataclasses
import errno
import json
import socket
from pathlib import Path
from typing import Annotated

import typer

from teleweld.cli._app import app, check_duration, ensure_writable, fail
from teleweld.robot import RsiConfigError
from teleweld.service import (
    ConfigError,
    ServiceConfig,
    describe_config,
    load_config,
    run_service,
)
from teleweld.wire import PageChannelError

__all__ = ["serve"]

_HELP = (
    "Run the real-time service of the cell: the robot controller is the clock. For every "
    "KUKA RSI <Rob> packet (UDP, default port 49152) it reads the pose source (49153) and the "
    "footswitch (49154), steps the input filter and the handover controller once, answers "
    "with the <Sen> correction (IPOC echoed) and sends one telemetry datagram to the GUI "
    "(127.0.0.1:49155). With --log (or [log] path) it writes the session log (MCAP) beside "
    "the loop. Runs until SIGINT/SIGTERM or --duration, then prints a summary. "
    "--check validates the configuration and prints what it would do."
)


@app.command("serve", help=_HELP)
def serve(
    config: Annotated[
        Path | None,
        typer.Option("--config", "-c", help="TOML configuration (default: built-in defaults)."),
    ] = None,
    check: Annotated[
        bool, typer.Option("--check", help="Validate the configuration, print it, exit.")
    ] = False,
    duration: Annotated[
        float | None,
        typer.Option("--duration", "-d", help="Seconds to serve (default: until a signal)."),
    ] = None,
    summary_json: Annotated[
        Path | None, typer.Option("--summary-json", help="Also write the summary as JSON here.")
    ] = None,
    log: Annotated[
        Path | None,
        typer.Option(
            "--log", help="Write the session log (MCAP) to this file (overrides [log] path)."
        ),
    ] = None,
) -> None:
    """Run the service (see the help text above)."""
    if duration is not None:
        check_duration(duration)
    try:
        settings = load_config(config) if config is not None else ServiceConfig()
        if log is not None:
            settings = dataclasses.replace(
                settings, log=dataclasses.replace(settings.log, path=str(log))
            )
        lines = describe_config(settings)
    except (ConfigError, RsiConfigError) as exc:
        fail(str(exc))
    if check:
        for line in lines:
            typer.echo(line)
        _check_hosts(settings)
        typer.echo("configuration OK")
        return
    ensure_writable(summary_json)  # before serving, not after a whole shift
    try:
        summary = run_service(settings, duration)
    except PageChannelError as exc:  # the page channel's directory is not this user's alone
        fail(str(exc))
    except OSError as exc:
        link = settings.link
        fail(
            f"cannot open the service's sockets (RSI {link.rsi_host}:{link.rsi_port}, pose "
            f"{link.pose_host}:{link.pose_port}, footswitch {link.footswitch_host}:"
            f"{link.footswitch_port}): {exc}; {_bind_hint(exc)}"
        )
    for line in summary.lines():
        typer.echo(line)
    if summary_json is not None:
        text = json.dumps(summary.to_dict(), indent=2, default=str, allow_nan=False)
        try:
            summary_json.write_text(text + "\n")
        except OSError as exc:
            fail(f"cannot write {summary_json}: {exc.strerror or exc} (the summary is above)")


def _check_hosts(settings: ServiceConfig) -> None:
    """Fail if a [link] host does not resolve: serve could not bind or send to it."""
    link = settings.link
    for name in ("rsi", "pose", "footswitch", "telemetry"):
        host = getattr(link, f"{name}_host")
        try:
            socket.getaddrinfo(host, None, type=socket.SOCK_DGRAM)
        except (OSError, UnicodeError) as exc:
            reason = getattr(exc, "strerror", None) or exc
            fail(f"{settings.source}: [link] {name}_host {host!r} does not resolve ({reason})")


def _bind_hint(exc: OSError) -> str:
    """What to look at when the service's sockets cannot be opened."""
    if exc.errno == errno.EADDRINUSE:
        return "is another service running (or another program on that port)?"
    if exc.errno == errno.EADDRNOTAVAIL:
        return "is that host an address of this machine?"
    if isinstance(exc, socket.gaierror):
        return "is the host's name spelled right ([link] *_host)?"
    return "check [link] in the configuration"
