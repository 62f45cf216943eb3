"""``teleweld session``: the paper's experiment end to end, offline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from teleweld.cell import CellSettings
from teleweld.cli._app import app, ensure_writable, fail
from teleweld.cli._robot_sim import tool_from_options
from teleweld.control import ControllerParams
from teleweld.extrapolation import DEFAULT_METHOD, METHODS, ExtrapolationParams
from teleweld.motion import PATTERNS
from teleweld.recording import RecordingError, read_recording
from teleweld.session import (
    DEFAULT_CAMERA,
    ROBOT_START_POSE,
    SessionResult,
    SessionWelder,
    plot_session,
    reach_report,
    robot_path,
    run_cell_session,
    simulate_welder_session,
    write_session_csv,
)

__all__ = ["session"]


def _describe(result: SessionResult) -> str:
    lines = []
    for switch in result.switches():
        lines.append(
            f"  t={switch['t_s']:7.3f} s  {switch['from']:>13} → {switch['to']:<13} "
            f"position jump {switch['position_jump_mm']:.3f} mm, velocity jump "
            f"{switch['velocity_jump_mm_s']:.2f} mm/s (typical per cycle "
            f"{switch['typical_velocity_change_mm_s']:.2f}; speed {switch['speed_mm_s']:.1f} mm/s)"
        )
    summary = result.summary()
    numerals = ["I", "II", "III", "IV", "V", "VI", "VII", "VIII"]
    for number, section in enumerate(summary["sections"]):
        shape = section["shape_error_pct"]
        shape_text = "" if shape is None else f", shape error {shape:.1f} % of the width"
        lines.append(
            f"  section {numerals[min(number, 7)]:<4} {section['state']:<13} "
            f"{section['start_s']:7.2f}-{section['end_s']:.2f} s{shape_text}"
        )
    for refusal in summary["refusals"]:
        lines.append(f"  t={refusal['t_s']:7.3f} s  refused: {refusal['reason']}")
    compute = summary["compute_us"]
    lines.append(
        f"  controller step: median {compute['median']:.1f} µs, p99 {compute['p99']:.1f} µs, "
        f"max {compute['max']:.1f} µs; {len(summary['alarms'])} alarms"
    )
    return "\n".join(lines)


def reach_text(reach: dict[str, Any]) -> str:
    """One line on the reach report of :func:`teleweld.session.reach_report`."""
    if reach["reachable"] is None:
        return f"reach ({reach['robot']}): not checked: {reach['error']}"
    where = ""
    if reach.get("stop_pose") is not None:
        x, y, z = reach["stop_pose"][:3]
        where = f" at X={x:.1f} Y={y:.1f} Z={z:.1f} mm"
    head = f"reach ({reach['robot']}): " + (
        "the commanded path stays within reach"
        if reach["reachable"]
        else f"would stop at t={reach['stop_t_s']:.2f} s{where} ({reach['stop_reason']})"
    )
    if reach["min_manipulability"] is None:
        return head
    return (
        f"{head}; min manipulability {reach['min_manipulability']:.3f}, joint-limit margin "
        f"{reach['min_limit_margin_deg']:.1f} deg ({reach['min_limit_margin_axis']})"
    )


def _robot_frame(
    config: Path | None, tool: str | None
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The tool frame and the robot's TCP at zero correction, for the reach report.

    The tool is ``--tool`` or the cell configuration's ``[robot.tool]``; the start is that
    configuration's ``[rsi] start_pose`` when it gives one, else the demo robot's
    :data:`~teleweld.session.ROBOT_START_POSE`.
    """
    tcp = tool_from_options(tool, config, "--config")
    if config is None:
        return tcp, ROBOT_START_POSE
    from teleweld.service import load_config  # read and checked by the line above

    start = load_config(config).rsi.start_pose
    return tcp, ROBOT_START_POSE if isinstance(start, str) else tuple(float(v) for v in start)


def _reach(
    result: SessionResult, tool: tuple[float, ...], robot_start: tuple[float, ...]
) -> dict[str, Any]:
    """The reach of the session's correction driven from the robot's start, for the TCP."""
    session_start = result.start_pose
    if session_start is None:  # pragma: no cover - every cell session says where it started
        session_start = tuple(float(v) for v in result.command[0])
    path = robot_path(result.command, session_start, robot_start)
    report = reach_report(path, result.sample_time, tool=tool)
    return {**report, "robot_start": list(robot_start)}


def _recording_session(
    input_csv: Path, press: list[float] | None, params: ControllerParams, writer: Any
) -> tuple[SessionResult, str]:
    dt = params.extrapolation.sample_time
    presses = sorted(press or [])
    if not presses:
        fail("--input needs at least one --press time")
    try:
        rec = read_recording(input_csv)
    except (RecordingError, ValueError) as exc:
        fail(str(exc))
    late = [p for p in presses if not rec.t[0] < p <= rec.t[-1]]
    if late:
        fail(f"--press {late[0]:g} s is outside the recording ({rec.t[0]:g} to {rec.t[-1]:g} s)")
    finite = np.flatnonzero(np.all(np.isfinite(rec.poses), axis=1))
    if finite.size == 0:
        fail(f"{input_csv}: no row with 6 finite numbers to start from")
    settings = CellSettings(
        controller=params, start_pose=tuple(float(v) for v in rec.poses[finite[0]])
    )
    n_cycles = int(np.floor((rec.t[-1] - rec.t[0]) / dt + 1e-9)) + 1
    result = run_cell_session(
        rec.t - rec.t[0],
        rec.poses,
        [p - rec.t[0] for p in presses],
        settings,
        n_cycles,
        log=writer,
    )
    return result, f"{input_csv.name}: session"


def _welder_session(
    pattern: str,
    extrapolate_at: float,
    resume_at: float,
    duration: float | None,
    seed: int,
    wobble: float,
    camera: bool,
    params: ControllerParams,
    writer: Any,
) -> tuple[SessionResult, str]:
    if pattern not in PATTERNS:
        fail(f"--pattern must be one of {', '.join(PATTERNS)}, got {pattern!r}")
    if not 0 < extrapolate_at < resume_at:
        fail(
            f"--extrapolate-at ({extrapolate_at:g} s) must be positive and before "
            f"--resume-at ({resume_at:g} s)"
        )
    total = duration if duration is not None else resume_at + 20.0
    if not total > resume_at:
        fail(f"--duration ({total:g} s) must be longer than --resume-at ({resume_at:g} s)")
    try:
        welder = SessionWelder(
            pattern=pattern,
            duration_s=total,
            handover_times=(extrapolate_at,),
            wobble_mm=wobble,
            seed=seed,
        )
        result = simulate_welder_session(
            welder,
            (extrapolate_at, resume_at),
            params,
            camera=DEFAULT_CAMERA if camera else None,
            log=writer,
        )
    except ValueError as exc:
        fail(str(exc))
    return result, f"{pattern} session (method {params.method}, seed {seed})"


@app.command()
def session(
    output: Annotated[
        Path,
        typer.Option(
            "--output", "-o", help="Session CSV to write, or a session log if it ends in .mcap."
        ),
    ],
    pattern: Annotated[str, typer.Option(help=f"Pattern: {', '.join(PATTERNS)}.")] = (
        "christmas-tree"
    ),
    extrapolate_at: Annotated[
        float, typer.Option(help="When the welder hands over to the extrapolation (s).")
    ] = 30.0,
    resume_at: Annotated[float, typer.Option(help="When the welder takes over again (s).")] = 72.0,
    duration: Annotated[float | None, typer.Option(help="Session length (s).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the synthetic welder.")] = 0,
    wobble: Annotated[float, typer.Option(help="Hand wobble RMS (mm, 1-3.5 Hz).")] = 1.0,
    method: Annotated[
        str, typer.Option(help=f"Extrapolation method: {', '.join(sorted(METHODS))}.")
    ] = DEFAULT_METHOD,
    camera: Annotated[
        bool, typer.Option(help="Film at 50 Hz and filter (else feed the 250 Hz hand).")
    ] = True,
    input_csv: Annotated[
        Path | None, typer.Option("--input", help="Drive the session by a recording instead.")
    ] = None,
    press: Annotated[
        list[float] | None, typer.Option(help="Press times for --input (repeat the option).")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Draw a figure like the paper's Fig. 8.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
    log: Annotated[
        Path | None, typer.Option("--log", help="Also write the session log (MCAP) here.")
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            "--config",
            help="The cell's TOML configuration (serve --config): the reach report drives "
            "the tip of its [robot.tool], from its [rsi] start_pose if it gives one.",
        ),
    ] = None,
    tool: Annotated[
        str | None,
        typer.Option(
            help="The torch's tool centre point x,y,z,a,b,c from the flange (mm, deg; A B C "
            "intrinsic Z-Y'-X''), as [robot.tool] (default the flange, or --config's)."
        ),
    ] = None,
) -> None:
    """Simulate a welding session: weld, hand over, reposition, take over again.

    The synthetic welder (or a recording with --input and --press) drives the handover
    controller cycle by cycle. Writes the commanded trajectory with the state per sample
    (CSV), or with -o FILE.mcap or --log FILE the session log (MCAP: every frame, press,
    cycle, event and fit; `teleweld replay` and `teleweld export` read it).

    The summary's reach report drives the session's correction on the KR 6 R900 sixx from
    the robot's start pose (the demo's 445, 0, 700 mm pointing down, or --config's [rsi]
    start_pose) for the tool's tip (--tool, or --config's [robot.tool]).
    """
    if method not in METHODS:
        fail(f"--method {method!r} is unknown; choose one of {', '.join(sorted(METHODS))}")
    if press and input_csv is None:
        fail(
            "--press needs --input (the synthetic welder presses at --extrapolate-at and "
            "--resume-at)"
        )
    if press and list(press) != sorted(press):
        fail(f"--press times must increase, got {', '.join(f'{p:g}' for p in press)}")
    mcap = output.suffix.lower() == ".mcap"
    if mcap and log is not None:
        fail(f"-o {output} is already the session log; --log is for a CSV -o")
    log_path = output if mcap else log
    ensure_writable(output)
    ensure_writable(log)
    ensure_writable(plot)
    tcp, robot_start = _robot_frame(config, tool)
    params = ControllerParams(extrapolation=ExtrapolationParams(), method=method)
    writer = None
    if log_path is not None:
        from teleweld.sessionlog import SessionLogWriter

        writer = SessionLogWriter.open(log_path, metadata={"writer": "teleweld session"})
        if writer.failed:
            fail(str(writer.error))
    try:
        if input_csv is not None:
            result, title = _recording_session(input_csv, press, params, writer)
        else:
            result, title = _welder_session(
                pattern, extrapolate_at, resume_at, duration, seed, wobble, camera, params, writer
            )
    finally:
        if writer is not None:
            writer.close()
    if writer is not None and writer.failed:
        fail(f"the session ran but its log could not be written: {writer.error}")
    if not mcap:
        write_session_csv(result, output)
    if plot is not None:
        plot_session(result, plot, title=title)
    summary = result.summary()
    summary["reach"] = _reach(result, tcp, robot_start)
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        typer.echo(f"{title}: wrote {result.t.size} cycles to {output}")
        typer.echo(_describe(result))
        typer.echo(f"  {reach_text(summary['reach'])}")
