"""``teleweld demo``: the main job — a whole simulated welding session on built-in defaults."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from teleweld.cli._app import app
from teleweld.control import ControllerParams
from teleweld.session import (
    SessionWelder,
    plot_session,
    simulate_welder_session,
    write_session_csv,
)

__all__ = ["demo"]


@app.command()
def demo(
    output_dir: Annotated[Path, typer.Option("--output-dir", help="Where the report goes.")] = Path(
        "out/demo"
    ),
    seed: Annotated[int, typer.Option(help="Seed of the synthetic welder.")] = 0,
) -> None:
    """Weld a Christmas-tree seam, hand over to the extrapolation and back, write a report.

    The synthetic welder welds for 30 s, presses the footswitch near the input box's wall,
    moves the hand back to the middle while the robot continues for 42 s (the paper's 41.2 s),
    takes up the pattern and presses again. The hand is filmed at 50 Hz and filtered, and the
    handover controller runs every 4 ms. Writes session.csv, session.png (like the paper's
    Fig. 8) and summary.json to the output folder.
    """
    from teleweld.cli._session import _describe

    params = ControllerParams()
    welder = SessionWelder(duration_s=90.0, handover_times=(30.0,), seed=seed)
    result = simulate_welder_session(welder, (30.0, 72.0), params)
    output_dir.mkdir(parents=True, exist_ok=True)
    write_session_csv(result, output_dir / "session.csv")
    plot_session(
        result,
        output_dir / "session.png",
        title=f"Christmas-tree seam, method {params.method}: tracking → extrapolation → back",
    )
    (output_dir / "summary.json").write_text(json.dumps(result.summary(), indent=2) + "\n")
    typer.echo(f"demo: {result.t.size} cycles of 4 ms ({result.t[-1]:.1f} s) simulated")
    typer.echo(_describe(result))
    typer.echo(f"report: {output_dir}/session.csv, session.png, summary.json")
