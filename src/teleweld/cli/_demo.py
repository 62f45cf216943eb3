"""``teleweld demo``: the main job — the whole simulated cell in real time, with the GUI.

Processes: the service (``teleweld serve``), the KUKA RSI robot simulator and the synthetic
welder's pose simulator (50 Hz camera), each in its own process (:class:`teleweld.service.
Cell`); in this process the GUI server (http://127.0.0.1:8000), which also relays the
welder's poses and presses so that the page can switch the cell to the pen. The service
writes ``session.mcap`` into the output folder as it runs, and the report there is made
from it (:mod:`teleweld.cli._demo_report`).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
import webbrowser
from pathlib import Path
from typing import Annotated, Any

import typer

from teleweld.cli._app import app, fail
from teleweld.cli._demo_report import LOG_NAME, write_demo_report
from teleweld.motion import PATTERNS

__all__ = ["demo", "demo_presses"]

log = logging.getLogger(__name__)

_FIT_WINDOW_S = 15.0
_MAX_DURATION_S = 3600.0
_ROBOT_START_Z_MM = 700.0
"""Where the demo's robot starts in z: the seam climbs about 2 mm/s along +z, and from the
robot simulator's default 890 mm it would reach the controller's default workspace wall
(1000 mm) after 55 s, where the workspace limit stops it (as it should)."""


def demo_presses(duration: float) -> tuple[float, ...]:
    """When the demo's welder presses the footswitch, for a demo of ``duration`` seconds.

    The paper's experiment on 90 s and more: hand over at 30 s, take over again at 72 s (the
    robot continues for 42 s, the paper's 41.2 s). Shorter demos scale it down: the first
    press once the 15 s fit window is full (at 17 s at the earliest), the second about 45 %
    of the duration later but at least 3 s before the end; too short for a second press,
    only the first; shorter than 18 s, none (nothing to extrapolate from).

    Parameters
    ----------
    duration : float
        Length of the demo (s), > 0.

    Returns
    -------
    tuple of float
        Press times (s from the start).
    """
    if not (math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a finite number of seconds > 0, got {duration!r}")
    if duration >= 90.0:
        return (30.0, 72.0)
    first = max(_FIT_WINDOW_S + 2.0, min(30.0, duration / 3.0))
    if first > duration - 1.0:
        return ()
    second = min(first + min(42.0, 0.45 * duration), duration - 3.0)
    if second < first + 2.0:
        return (first,)
    return (round(first, 3), round(second, 3))


def _robot_start_pose() -> tuple[float, ...]:
    from teleweld.robot import DEFAULT_START_POSE

    pose = list(DEFAULT_START_POSE)
    pose[2] = _ROBOT_START_Z_MM
    return tuple(pose)


def _local(address: tuple[str, int]) -> tuple[str, int]:
    """A bound address as a destination (a wildcard host means this machine)."""
    host, port = address[:2]
    return ("127.0.0.1" if host in ("", "0.0.0.0") else host), port


def _service_parts() -> Any:
    try:
        import teleweld.service as service
    except ImportError as exc:  # pragma: no cover - the service ships with the package
        fail(
            f"the real-time service is not available ({exc}); "
            "`teleweld session` runs the same experiment offline"
        )
    return service


@app.command()
def demo(
    output_dir: Annotated[Path, typer.Option("--output-dir", help="Where the report goes.")] = Path(
        "out/demo"
    ),
    duration: Annotated[
        float, typer.Option(help="Seconds the cell runs (the robot is the clock).")
    ] = 90.0,
    headless: Annotated[
        bool, typer.Option("--headless", help="No GUI server (for CI); the report only.")
    ] = False,
    gui_host: Annotated[str, typer.Option(help="Address of the operator page.")] = "127.0.0.1",
    gui_port: Annotated[int, typer.Option(help="Port of the operator page.")] = 8000,
    gui_token: Annotated[
        str | None,
        typer.Option(
            envvar="TELEWELD_GUI_TOKEN",
            help="Access token of the page (open it as /?token=…); needed for a "
            "non-loopback --gui-host.",
            show_default=False,
        ),
    ] = None,
    open_browser: Annotated[
        bool, typer.Option("--open", help="Open the operator page in the default browser.")
    ] = False,
    pattern: Annotated[str, typer.Option(help=f"Weave: {', '.join(PATTERNS)}.")] = (
        "christmas-tree"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the synthetic welder and camera.")] = 0,
) -> None:
    """Run the simulated cell in real time: weld, hand over to the extrapolation and back.

    Synthetic welder → 50 Hz camera → input filter → handover controller → KUKA RSI over
    loopback UDP → robot simulator, with the operator page at http://127.0.0.1:8000 (space
    bar or the button is the footswitch; the page can switch the pose source to a pen,
    touch or mouse). The welder hands over near the box's wall and takes over again
    (at 30 s and 72 s on the default 90 s). Writes session.csv, session.png (like the
    paper's Fig. 8), executed.csv (the robot simulator's trajectory) and summary.json to
    the output folder. The offline experiment is `teleweld session`.
    """
    if not (math.isfinite(duration) and 0 < duration <= _MAX_DURATION_S):
        fail(f"--duration must be in (0, {_MAX_DURATION_S:g}] s, got {duration:g}")
    if pattern not in PATTERNS:
        fail(f"--pattern must be one of {', '.join(PATTERNS)}, got {pattern!r}")
    if seed < 0:
        fail(f"--seed must be >= 0, got {seed}")
    if not 1 <= gui_port <= 65535:
        fail(f"--gui-port must be in 1..65535, got {gui_port}")
    service = _service_parts()

    presses = demo_presses(duration)
    # Every UDP port of the cell is ephemeral, so a demo never collides with anything.
    config = service.ServiceConfig().with_ports(rsi_port=0, pose_port=0, footswitch_port=0)
    config = dataclasses.replace(config, log=service.LogConfig(path=str(output_dir / LOG_NAME)))
    gui, recorder, telemetry_port, pose_options = _start_page(
        headless, gui_host, gui_port, gui_token, config.box
    )
    config = config.with_ports(telemetry_port=telemetry_port)
    quiet = logging.getLogger().getEffectiveLevel() > logging.DEBUG
    cell = service.Cell(
        config,
        duration=duration,
        presses=presses,
        pattern=pattern,
        seed=seed,
        pose_options=pose_options,
        robot_options={"start_pose": _robot_start_pose()},
        # every alarm is in the page and the report; the children's log only with -v
        log_level=logging.ERROR if quiet else logging.DEBUG,
    )
    typer.echo(
        f"demo: starting the cell ({duration:g} s, {pattern}, presses at "
        f"{', '.join(f'{p:g} s' for p in presses) or 'none: too short to hand over'})"
    )
    result = None
    interrupted = False
    started = time.monotonic()
    try:
        try:
            cell.start()
        except service.CellError as exc:
            fail(str(exc))
        except KeyboardInterrupt:
            fail("interrupted while the cell was starting; no report")
        if gui is not None:
            gui.app.state.footswitch.address = _local(cell.addresses["footswitch"])
            gui.app.state.poses.address = _local(cell.addresses["pose"])
            typer.echo(f"operator page: {gui.url}  (space bar = footswitch)")
            if open_browser:
                webbrowser.open(gui.url)
        try:
            result = cell.wait()
        except KeyboardInterrupt:
            interrupted = True
            typer.echo(f"demo: interrupted after {time.monotonic() - started:.1f} s")
        except service.CellError as exc:
            typer.echo(f"demo: the cell failed: {exc}", err=True)
    finally:
        cell.close()
        pen_used = gui is not None and gui.app.state.poses.forwarded["pen"] > 0
        if gui is not None:
            gui.stop()
        recorder.stop()
    write_demo_report(output_dir, result, config, presses, pattern, seed, duration, pen_used)
    if interrupted or result is None:
        raise typer.Exit(code=1)


def _start_page(
    headless: bool, host: str, port: int, token: str | None, box: Any
) -> tuple[Any, Any, int, dict[str, Any]]:
    """The operator page (or, headless, only a telemetry recorder) before the cell starts.

    Returns the GUI server (None when headless), the recorder, the telemetry port the
    service must send to, and the pose simulator's options (the page relays its datagrams).
    """
    from teleweld.gui import GuiConfig, GuiServer, TelemetryRecorder

    if headless:
        recorder = TelemetryRecorder(port=0).start()
        return None, recorder, recorder.address[1], {}
    recorder = TelemetryRecorder()
    try:
        gui_config = GuiConfig(
            host=host,
            http_port=port,
            telemetry_port=0,
            relay_port=0,
            footswitch_relay_port=0,
            box=box,
            access_token=token,
        )
    except ValueError as exc:
        fail(str(exc).replace("--host", "--gui-host").replace("--token", "--gui-token"))
    try:
        gui = GuiServer(gui_config, on_message=recorder.record).start()
    except (OSError, RuntimeError) as exc:
        fail(f"{exc} (or run with --headless)")
    state = gui.app.state
    options = {
        "port": state.relay_address[1],
        "footswitch_port": state.footswitch_relay_address[1],
    }
    return gui, recorder, state.telemetry_address[1], options
