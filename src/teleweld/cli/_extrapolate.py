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

__all__ = ["extrapolate", "window_gaps"]

_MAX_DURATION_S = 3600.0
"""The longest extrapolation written (s): an hour, 900,000 samples."""

_MAX_DROPOUT_S = 0.1
"""The longest pause between samples taken as no gap: the cell's own (``[filter]
max_dropout_s``), after which it takes the hand as lost."""


def window_gaps(t: np.ndarray, start: float, end: float) -> list[list[float]]:
    """The pauses longer than :data:`_MAX_DROPOUT_S` between samples within a fit window.

    Parameters
    ----------
    t : ndarray, shape (N,)
        The recording's sample times (s), increasing.
    start, end : float
        The fit window (s).

    Returns
    -------
    list of [float, float]
        Each gap's last sample before it and first after it (s), in order.
    """
    t = np.asarray(t, dtype=float)
    lo = max(int(np.searchsorted(t, start, side="right")) - 1, 0)
    hi = int(np.searchsorted(t, end, side="left"))
    inside = t[lo : hi + 1]
    wide = np.flatnonzero(np.diff(inside) > _MAX_DROPOUT_S + 1e-9)
    return [[float(inside[i]), float(inside[i + 1])] for i in wide]


def _resampled_words(source_hz: float | None, grid_hz: float) -> str:
    if source_hz is not None and abs(source_hz / grid_hz - 1.0) > 0.01:
        return f"recording resampled from {source_hz:.1f} Hz to {grid_hz:g} Hz"
    return f"recording interpolated onto the {grid_hz:g} Hz grid where it has no sample on it"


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
    check_duration(duration, _MAX_DURATION_S)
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
    except ValueError as exc:  # in the options' words
        words = str(exc).replace("tremor_threshold_mm", "--threshold")
        fail(words.replace("fit_window_s", "--fit-window"))
    try:
        rec = read_recording(recording)
        end = rec.t[-1] if at is None else at
        t_window, window, resampled = uniform_window(
            rec, end, params.sample_time, params.fit_window_samples
        )
    except RecordingError as exc:
        fail(str(exc))
    gaps = window_gaps(rec.t, float(t_window[0]), float(end))
    for start, stop in gaps:
        typer.echo(
            f"warning: {recording} has no sample for {stop - start:.3f} s inside the fit window "
            f"(t={start:g} to {stop:g} s): the fit sees a spline across it, not the hand's "
            f"motion (the cell takes a hand as lost after {_MAX_DROPOUT_S:g} s without a pose)",
            err=True,
        )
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
            "gaps_s": gaps,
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
        lines.append(_resampled_words(source_rate, 1 / params.sample_time))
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
