"""``teleweld export``: a session log (MCAP) as CSV tables."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from teleweld.cli._app import app, ensure_writable, fail
from teleweld.sessionlog import SessionLogError, export_csv, read_session

__all__ = ["export"]


@app.command()
def export(
    session: Annotated[Path, typer.Argument(help="The session log (.mcap).")],
    csv: Annotated[
        Path, typer.Option("--csv", help="Folder for the CSV tables (one per record kind).")
    ],
) -> None:
    """Export a session log as CSV tables.

    session.csv (t,x,y,z,a,b,c of the command, state, hand), cycles.csv (margin, compute
    time, velocities), frames.csv (a recording of the raw frames), presses, events,
    alarms, link (what the robot link reported), fits and diagnostics.
    """
    ensure_writable(csv, directory=True)
    try:
        log = read_session(session)
    except SessionLogError as exc:
        fail(str(exc))
    files = export_csv(log, csv)
    if log.truncated:
        typer.echo(f"warning: {session} is truncated: {log.problem}", err=True)
    typer.echo(
        f"{session}: {log.cycles.t.size} cycles, {log.frames.t.size} frames, "
        f"{len(log.events)} events, {len(log.alarms)} alarms -> {len(files)} files in {csv}"
    )
