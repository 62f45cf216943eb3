"""``teleweld extrapolate``: fit on a recording and write the extrapolation."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from teleweld.cli._app import app, check_duration, ensure_writable, fail
from teleweld.extrapolation import (
    DEFAULT_METHOD,
    METHODS,
    ExtrapolationError,
    ExtrapolationParams,
    make_method,
)
from teleweld.recording import RecordingError, read_recording, uniform_window, write_recording

__all__ = ["extrapolate"]


@app.command()
def extrapolate(
    recording: Annotated[Path, typer.Argument(help="Recording CSV (header t,x,y,z,a,b,c).")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Where to write the extrapolation CSV.")
    ],
    at: Annotated[
        float | None, typer.Option(help="Activation time T in s (default: the last sample).")
    ] = None,
    duration: Annotated[float, typer.Option(help="Seconds to extrapolate after T.")] = 30.0,
    plot: Annotated[Path | None, typer.Option(help="Also draw the result to this PNG.")] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the fit summary as one JSON object.")
    ] = False,
    method: Annotated[
        str, typer.Option(help=f"Extrapolation method: {', '.join(sorted(METHODS))}.")
    ] = DEFAULT_METHOD,
    axes: Annotated[
        str, typer.Option(help="Extrapolated axes: yz (the paper) or xyz (pipes).")
    ] = "yz",
    threshold: Annotated[
        float,
        typer.Option(help="Tremor threshold: residual RMS (mm) at or below which a line."),
    ] = ExtrapolationParams.tremor_threshold_mm,
    fit_window: Annotated[
        float, typer.Option(help="Fit window before T, in s.")
    ] = ExtrapolationParams.fit_window_s,
) -> None:
    """Fit the extrapolation on the window before T and continue it for a duration.

    OUT.csv has the recording's header and starts with the first sample after T. Bad input
    prints one line on stderr and exits with code 2.
    """
    check_duration(duration)
    if at is not None and np.isnan(at):
        fail("--at must be a time in seconds, got nan")
    if method not in METHODS:
        fail(f"--method {method!r} is unknown; choose one of {', '.join(sorted(METHODS))}")
    ensure_writable(output)
    ensure_writable(plot)
    if axes not in ("yz", "xyz"):
        fail(f"--axes must be yz or xyz, got {axes!r}")
    try:
        params = ExtrapolationParams(tremor_threshold_mm=threshold, fit_window_s=fit_window)
    except ValueError as exc:
        fail(str(exc))
    try:
        rec = read_recording(recording)
        end = rec.t[-1] if at is None else at
        t_window, window, resampled = uniform_window(
            rec, end, params.sample_time, params.fit_window_samples
        )
    except RecordingError as exc:
        fail(str(exc))
    if round(duration / params.sample_time) < 1:
        fail(f"--duration {duration:g} s is shorter than one sample ({params.sample_time:g} s)")
    try:
        model = make_method(method, params, axes=tuple(axes)).fit(window)
    except (ExtrapolationError, ValueError) as exc:
        fail(f"{recording}: cannot extrapolate at t={end:g} s: {exc}")

    k = np.arange(1, round(duration / params.sample_time) + 1)
    t_out = end + k * params.sample_time
    poses = model.horizon(k)
    write_recording(
        output,
        t_out,
        poses,
        comments=[f"teleweld extrapolate {recording} --at {end:g} --method {method}"],
    )
    summary = model.summary()
    source_rate = 1.0 / rec.median_interval() if len(rec.t) > 1 else None
    summary.update(
        {
            "at_s": float(end),
            "duration_s": float(duration),
            "samples": int(k.size),
            "source_rate_hz": source_rate,
            "resampled": bool(resampled),
        }
    )
    if plot is not None:
        from teleweld.figures import plot_extrapolation

        plot_extrapolation(
            t_window, window, t_out, poses, plot, title=f"{recording.name}: {model.mode}"
        )
    if as_json:
        typer.echo(json.dumps(summary))
        return
    lines = [f"mode: {summary['mode']} (method {method}), activation at t={end:g} s"]
    if resampled:
        lines.append(
            f"recording resampled from {source_rate:.1f} Hz to {1 / params.sample_time:g} Hz"
        )
    for name, axis in summary["axes"].items():
        period = "-" if axis["period_s"] is None else f"{axis['period_s']:.3f} s"
        lines.append(
            f"  {name}: {axis['mode']:<7} residual RMS {axis['residual_rms_mm']:.2f} mm, "
            f"slope {axis['slope_mm_per_s']:.3f} mm/s, period {period}, "
            f"gain {axis['gain']:.3f}, offset {axis['offset_mm']:.3f} mm"
        )
    # the seconds of the samples written (the duration rounded to whole samples)
    lines.append(f"wrote {params.window_words(k.size)} to {output}")
    typer.echo("\n".join(lines))
