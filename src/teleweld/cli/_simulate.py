"""``teleweld simulate``: write a synthetic weld recording with its ground truth.

The recording is the project's CSV (``t,x,y,z,a,b,c``, see :mod:`teleweld.recording`) with
the ground truth in the extra columns ``x_true, y_true, z_true, a_true, b_true, c_true``
(the intended motion without tremor and wobble). With ``--camera`` the rows are the 50 Hz
camera frames that arrived: ``t`` is the nominal frame time, the extra column ``t_capture``
the true (jittered) capture time, and the truth is taken at the capture time. Comment
lines record the pattern, operator and camera parameters and the seed.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import typer

from teleweld.cli._app import app, ensure_writable, fail
from teleweld.motion import (
    PATTERNS,
    CameraModel,
    OperatorModel,
    camera_frames,
    standard_pattern,
    synthesize_weld,
)
from teleweld.recording import POSE_COLUMNS, write_recording

__all__ = ["simulate"]

_log = logging.getLogger(__name__)

_TRUTH_COLUMNS = tuple(f"{c}_true" for c in POSE_COLUMNS)
_MAX_DURATION_S = 3600.0


_HELP = (
    "Write a synthetic weld: observed motion plus ground truth.\n\n"
    "Rows are the 250 Hz hand motion (sample time 0.004 s), or with --camera the 50 Hz camera "
    "frames that arrived (t = nominal frame time, extra column t_capture = true capture time). "
    "The extra columns x_true, y_true, z_true, a_true, b_true, c_true hold the ground truth: "
    "the intended motion without tremor and wobble (at the capture time for camera frames). "
    "Comment lines record the pattern, operator and camera parameters and the seed."
)


@app.command(help=_HELP)
def simulate(
    output: Annotated[Path, typer.Option("--output", "-o", help="CSV file to write.")],
    pattern: Annotated[
        str, typer.Option("--pattern", "-p", help=f"Pattern kind: {', '.join(PATTERNS)}.")
    ] = "christmas-tree",
    duration: Annotated[
        float, typer.Option("--duration", "-d", help="Length in seconds, in (0, 3600].")
    ] = 60.0,
    seed: Annotated[int, typer.Option(help="Seed of every random part (non-negative).")] = 0,
    wobble: Annotated[
        float | None,
        typer.Option(help="Wobble RMS per axis in mm, 1-3.5 Hz (default 1.0)."),
    ] = None,
    tremor: Annotated[
        float | None,
        typer.Option(help="Physiological tremor RMS per axis in mm, 8-12 Hz (default 0.2)."),
    ] = None,
    width: Annotated[float | None, typer.Option(help="Weave width in mm.")] = None,
    period: Annotated[float | None, typer.Option(help="Weave period in s.")] = None,
    speed: Annotated[float | None, typer.Option(help="Travel speed in mm/s.")] = None,
    direction: Annotated[
        float | None,
        typer.Option(help="Travel direction, degrees from +z towards +y (default 0)."),
    ] = None,
    drift: Annotated[
        bool,
        typer.Option(
            "--drift/--no-drift", help="Slow drift of period, width, direction and speed."
        ),
    ] = True,
    camera: Annotated[
        bool,
        typer.Option(help="Write the 50 Hz camera frames instead of the 250 Hz hand motion."),
    ] = False,
) -> None:
    """Write a synthetic weld recording with its ground truth (see the module docstring)."""
    if pattern not in PATTERNS:
        fail(f"--pattern must be one of {', '.join(PATTERNS)} (got {pattern!r})")
    if not 0 < duration <= _MAX_DURATION_S:
        fail(f"--duration must be in (0, {_MAX_DURATION_S:g}] seconds (got {duration:g})")
    if seed < 0:
        fail(f"--seed must be a non-negative integer (got {seed})")
    overrides = {
        name: value
        for name, value in (
            ("width_mm", width),
            ("period_s", period),
            ("travel_speed_mm_s", speed),
            ("direction_deg", direction),
        )
        if value is not None
    }
    options = {
        "width_mm": "--width",
        "period_s": "--period",
        "travel_speed_mm_s": "--speed",
        "direction_deg": "--direction",
    }
    ensure_writable(output)
    operator_fields: dict[str, float] = {}
    if wobble is not None:
        operator_fields["wobble_rms_mm"] = wobble
    if tremor is not None:
        operator_fields["tremor_rms_mm"] = tremor
    if not drift:
        operator_fields.update(
            period_drift=0.0, width_drift=0.0, direction_drift_deg=0.0, speed_drift=0.0
        )
    try:
        weave = standard_pattern(pattern, **overrides)
    except ValueError as exc:
        fail(_with_option(str(exc), options))
    try:
        operator = OperatorModel(**operator_fields)
    except ValueError as exc:
        fail(_with_option(str(exc), {"wobble_rms_mm": "--wobble", "tremor_rms_mm": "--tremor"}))
    weld = synthesize_weld(weave, operator, duration, seed=seed)
    comments = [
        "teleweld simulate: synthetic weld",
        weave.describe(),
        operator.describe(),
        f"seed={seed} duration_s={duration:g} sample_time_s={weld.sample_time:g}",
        "columns x_true..c_true: ground truth (intended motion without tremor and wobble)",
    ]
    if camera:
        cam = CameraModel()
        frames = camera_frames(weld, cam, seed=seed)
        comments.insert(3, cam.describe())
        comments.append("column t_capture: true capture time; t is the nominal frame time")
        extra = {"t_capture": frames.capture_t}
        extra.update({name: frames.truth[:, i] for i, name in enumerate(_TRUTH_COLUMNS)})
        write_recording(output, frames.t, frames.poses, extra=extra, comments=comments)
        _log.info(
            "wrote %d camera frames (%d dropped) to %s",
            len(frames.t),
            frames.n_frames - len(frames.t),
            output,
        )
    else:
        extra = {name: weld.truth[:, i] for i, name in enumerate(_TRUTH_COLUMNS)}
        write_recording(output, weld.t, weld.poses, extra=extra, comments=comments)
        _log.info("wrote %d samples to %s", len(weld.t), output)


def _with_option(message: str, options: dict[str, str]) -> str:
    """Name the command-line option instead of the library parameter in a message."""
    for name, option in options.items():
        if message.startswith(name + " "):
            return option + message[len(name) :]
    return message
