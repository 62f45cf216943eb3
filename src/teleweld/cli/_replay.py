"""``teleweld replay``: a recorded session through the cell again, with other settings."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated, Any

import typer

from teleweld.cli._app import app, ensure_writable, fail
from teleweld.extrapolation import METHODS

__all__ = ["replay"]


def _number(value: Any, unit: str, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return f"{value:.{digits}f}{unit}"


def report_lines(comparison: dict[str, Any]) -> list[str]:
    """The comparison of :func:`teleweld.session.compare_sessions` in lines, old vs new."""
    lines = []
    command = comparison["command"]
    if command["identical"]:
        lines.append(f"commanded trajectory: identical over {command['cycles'][1]} cycles")
    else:
        diff = ", ".join(f"{v:.4g}" for v in command["max_difference"])
        lines.append(
            f"commanded trajectory differs from cycle {command['first_difference_cycle']} "
            f"on (largest difference x y z a b c: {diff} mm/deg)"
        )
    for name in ("original", "replay"):
        run = comparison[name]
        lines.append(f"{name}: {run['path']} (method {run['method']}, {run['cycles']} cycles)")
        for s in run["switches"]:
            lines.append(
                f"  t={s['t_s']:7.3f} s {s['from']:>13} → {s['to']:<13} jump "
                f"{s['position_jump_mm']:.3f} mm, {s['velocity_jump_mm_s']:.2f} mm/s"
            )
        for f in run["fits"]:
            lines.append(
                f"  t={f['t_s']:7.3f} s fit {f['method']} {f['mode']}: period "
                f"{_number(f['period_s'], ' s')}, confidence {_number(f['confidence'], '', 2)}"
            )
        for s in run["sections"]:
            if s["shape_error_pct"] is not None:
                lines.append(
                    f"  {s['state']:<13} {s['start_s']:.1f}-{s['end_s']:.1f} s: shape error "
                    f"{s['shape_error_pct']:.1f} % of the width"
                )
        for r in run["refusals"]:
            lines.append(f"  t={r['t_s']:7.3f} s refused: {r['reason']}")
    return lines


@app.command()
def replay(
    session: Annotated[Path, typer.Argument(help="The recorded session log (.mcap).")],
    output: Annotated[Path, typer.Option("--output", "-o", help="The new session log.")],
    method: Annotated[
        str | None,
        typer.Option(help=f"Extrapolation method: {', '.join(sorted(METHODS))}."),
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Override a setting: section.key=value (sections cell, controller, "
            "extrapolation, limits, filter, box; repeat the option).",
        ),
    ] = None,
) -> None:
    """Replay a session log's camera frames and presses through a fresh cell cycle.

    The cell is built from the settings recorded in the log, with --method and --set
    applied. Writes the new log and, beside it, NEW.report.json and NEW.report.txt: old
    against new (the command cycle by cycle, jumps at the switches, refusals, the period
    and confidence of each fit, the shape error where the log names its welder).
    """
    from teleweld.session import compare_sessions, recorded_settings, replay_session
    from teleweld.sessionlog import SessionLogError, read_session, settings_with

    if method is not None and method not in METHODS:
        fail(f"--method {method!r} is unknown; choose one of {', '.join(sorted(METHODS))}")
    ensure_writable(output)
    if output.resolve() == session.resolve():
        fail(f"-o {output} is the recorded log itself; write the replay to another file")
    try:
        log = read_session(session)
    except SessionLogError as exc:
        fail(str(exc))
    overrides = [*(set_ or []), *([f"controller.method={method}"] if method else [])]
    try:
        settings = settings_with(recorded_settings(log), overrides)
    except ValueError as exc:
        fail(str(exc))
    if log.truncated:
        typer.echo(f"warning: {session} is truncated ({log.problem}); replaying what it holds")
    try:
        run = replay_session(log, settings, output, overrides=json.dumps(overrides))
    except ValueError as exc:
        fail(str(exc))
    if run.error:
        fail(f"the replay ran but its log could not be written: {run.error}")
    comparison = compare_sessions(log, read_session(output))
    comparison["overrides"] = overrides
    comparison["inputs_by"] = run.by
    stem = output.with_suffix("")
    Path(f"{stem}.report.json").write_text(json.dumps(comparison, indent=2) + "\n")
    lines = report_lines(comparison)
    Path(f"{stem}.report.txt").write_text("\n".join(lines) + "\n")
    typer.echo(f"replayed {run.cycles} cycles of {session} → {output} (inputs by {run.by})")
    typer.echo("\n".join(lines))
    typer.echo(f"report: {stem}.report.json, {stem}.report.txt")
