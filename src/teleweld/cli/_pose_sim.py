"""``teleweld pose-sim``: stream a synthetic welder as ``pose`` datagrams, in real time."""

from __future__ import annotations

import math
import signal
from typing import Annotated

import typer

from teleweld.cli._app import app, check_duration, fail
from teleweld.motion import PATTERNS
from teleweld.security import key_from_environment
from teleweld.service import PoseSimulator

__all__ = ["pose_sim"]

_HELP = (
    "Stream a synthetic welder (filmed at 50 Hz: jitter, noise, dropped frames) as 'pose' "
    "datagrams to the service, in real time, and send a 'footswitch' datagram at every "
    "--press time (seconds from the start; repeatable). The odd presses hand over to the "
    "extrapolation, and after each the welder moves the hand back to the middle of the "
    "input box. It only sends to --host (default loopback)."
)


@app.command("pose-sim", help=_HELP)
def pose_sim(
    host: Annotated[str, typer.Option(help="The service's address.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="The service's pose port.")] = 49153,
    footswitch_port: Annotated[int, typer.Option(help="The service's footswitch port.")] = 49154,
    duration: Annotated[
        float, typer.Option("--duration", "-d", help="Seconds to stream, in (0, 86400].")
    ] = 60.0,
    press: Annotated[
        list[float] | None, typer.Option("--press", help="Footswitch press time (s); repeatable.")
    ] = None,
    pattern: Annotated[str, typer.Option(help=f"Pattern: {', '.join(PATTERNS)}.")] = (
        "christmas-tree"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the welder and the camera (>= 0).")] = 0,
    wobble: Annotated[float, typer.Option(help="Hand wobble RMS (mm, 1-3.5 Hz).")] = 1.0,
    tremor: Annotated[float, typer.Option(help="Hand tremor RMS (mm, 8-12 Hz).")] = 0.2,
) -> None:
    """Stream the welder (see the help text above)."""
    presses = sorted(press or [])
    check_duration(duration, 86400.0)
    for value in presses:
        if not (math.isfinite(value) and 0 <= value < duration):
            fail(f"--press {value:g} must be a time in [0, --duration={duration:g}) seconds")
    if len(set(presses)) != len(presses):
        fail("--press times must differ")
    try:
        simulator = PoseSimulator(
            host=host,
            port=port,
            footswitch_port=footswitch_port,
            duration=duration,
            presses=presses,
            pattern=pattern,
            seed=seed,
            wobble_mm=wobble,
            tremor_mm=tremor,
            key=key_from_environment(),  # the cell's key ($TELEWELD_KEY) seals every datagram
        )
    except ValueError as exc:  # KeyFormatError included
        fail(str(exc))
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: simulator.stop())
    try:
        result = simulator.run()
    except OSError as exc:
        fail(f"cannot send to {host}:{port} ({exc})")
    typer.echo(
        f"pose-sim {result.stop_reason} after {result.run_s:.1f} s: {result.frames} frames of "
        f"{result.frames_due} due, {result.presses} presses, {result.send_errors} send errors, "
        f"at worst {result.max_behind_ms:.1f} ms behind schedule"
    )
