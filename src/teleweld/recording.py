"""Recordings of poses: the CSV format every teleweld command reads and writes.

A recording is a text file with the header ``t,x,y,z,a,b,c`` (seconds, millimetres,
degrees). Lines starting with ``#`` are comments and blank lines are skipped; columns
beyond the seven are carried along as :attr:`Recording.extra` (for example the ground
truth that ``teleweld simulate`` writes) and are otherwise ignored.

Every problem is reported as a :class:`RecordingError` that names the file and the line.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

__all__ = [
    "COLUMNS",
    "POSE_COLUMNS",
    "Recording",
    "RecordingError",
    "read_recording",
    "resample",
    "uniform_window",
    "write_recording",
]

POSE_COLUMNS: tuple[str, ...] = ("x", "y", "z", "a", "b", "c")
"""The pose columns, in order: position (mm) and orientation angles (deg)."""

COLUMNS: tuple[str, ...] = ("t", *POSE_COLUMNS)
"""The mandatory columns of a recording, in the order they are written."""


class RecordingError(ValueError):
    """A recording that cannot be used, with the file and line that show why."""

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None):
        self.path = path
        self.line = line
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f" line {line}"
            where += ": "
        super().__init__(where + message)


@dataclass(frozen=True)
class Recording:
    """Poses over time.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times in seconds, strictly increasing.
    poses : ndarray, shape (N, 6)
        x, y, z (mm) and a, b, c (deg) per sample.
    extra : dict of str to ndarray
        Further numeric columns, by header name.
    path : str or None
        Where the recording was read from.
    """

    t: np.ndarray
    poses: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    path: str | None = None

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, in seconds."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def median_interval(self) -> float:
        """Median time between samples, in seconds (nan for fewer than two samples)."""
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else math.nan


def _parse_float(text: str) -> float:
    return float(text)  # raises ValueError for anything float() does not accept


def read_recording(path: str | Path) -> Recording:
    """Read a recording from a CSV file.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    Recording
        The samples, with any extra numeric columns in ``extra``.

    Raises
    ------
    RecordingError
        If the file is missing, a mandatory column is missing, a line has the wrong number
        of fields or a value that is not a finite number, or time does not increase strictly.
        The message names the line.
    """
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8-sig")  # a BOM (Excel) is fine
    except FileNotFoundError:
        raise RecordingError("no such file", path=name) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingError(f"cannot read the file ({exc})", path=name) from None

    header: list[str] | None = None
    header_line = 0
    rows: list[list[float]] = []
    extra_rows: dict[str, list[float]] = {}
    extra_ok: dict[str, bool] = {}
    index: dict[str, int] = {}
    previous_t = -math.inf
    previous_line = 0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        if header is None:
            header, header_line = fields, number
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                raise RecordingError(
                    f"missing column{'s' if len(missing) > 1 else ''} "
                    f"{', '.join(repr(c) for c in missing)} (header is {','.join(header)}; "
                    f"a recording needs {','.join(COLUMNS)})",
                    path=name,
                    line=number,
                )
            if len(set(header)) != len(header):
                raise RecordingError("header repeats a column name", path=name, line=number)
            index = {c: header.index(c) for c in header}
            for c in header:
                if c not in COLUMNS:
                    extra_rows[c] = []
                    extra_ok[c] = True
            continue
        if len(fields) != len(header):
            raise RecordingError(
                f"has {len(fields)} fields, the header (line {header_line}) has {len(header)}",
                path=name,
                line=number,
            )
        values: list[float] = []
        for column in COLUMNS:
            cell = fields[index[column]]
            try:
                value = _parse_float(cell)
            except ValueError:
                raise RecordingError(
                    f"column {column!r} is not a number: {cell!r}", path=name, line=number
                ) from None
            if not math.isfinite(value):
                raise RecordingError(
                    f"column {column!r} is {cell} (values must be finite)", path=name, line=number
                )
            values.append(value)
        t = values[0]
        if t == previous_t:
            raise RecordingError(
                f"duplicate time {t:g} s (also on line {previous_line})", path=name, line=number
            )
        if t < previous_t:
            raise RecordingError(
                f"time {t:g} s is before the previous sample's {previous_t:g} s "
                f"(line {previous_line}); times must increase",
                path=name,
                line=number,
            )
        previous_t, previous_line = t, number
        rows.append(values)
        for column, column_values in extra_rows.items():
            if not extra_ok[column]:
                continue
            try:
                column_values.append(_parse_float(fields[index[column]]))
            except ValueError:
                extra_ok[column] = False  # a non-numeric extra column is simply ignored
    if header is None:
        raise RecordingError(
            f"is empty: no header line (a recording needs {','.join(COLUMNS)})", path=name
        )
    if not rows:
        raise RecordingError("has a header but no samples", path=name)
    data = np.asarray(rows, dtype=float)
    extra = {c: np.asarray(v, dtype=float) for c, v in extra_rows.items() if extra_ok[c]}
    return Recording(t=data[:, 0].copy(), poses=data[:, 1:].copy(), extra=extra, path=name)


def write_recording(
    path: str | Path,
    t: np.ndarray,
    poses: np.ndarray,
    *,
    extra: Mapping[str, np.ndarray] | None = None,
    comments: Iterable[str] = (),
    precision: int = 6,
) -> None:
    """Write a recording as CSV.

    Parameters
    ----------
    path : str or Path
        The file to write (parent folders are created).
    t : array_like, shape (N,)
        Sample times in seconds.
    poses : array_like, shape (N, 6)
        x, y, z, a, b, c per sample.
    extra : mapping of str to array_like, optional
        Further columns, written after the seven mandatory ones: integer and boolean ones
        (counters such as the robot's IPOC, flags) as integers, the rest with
        ``precision``.
    comments : iterable of str
        Lines written at the top, each prefixed with ``# ``.
    precision : int
        Digits after the decimal point.
    """
    t = np.asarray(t, dtype=float)
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != len(POSE_COLUMNS) or poses.shape[0] != t.shape[0]:
        raise ValueError(f"poses must have shape ({t.shape[0]}, 6), got {poses.shape}")
    extra = dict(extra or {})
    for column, values in extra.items():
        if column in COLUMNS:
            raise ValueError(f"extra column {column!r} clashes with a mandatory column")
        if np.shape(values) != t.shape:
            raise ValueError(f"extra column {column!r} must have shape {t.shape}")
    columns = [np.asarray(v) for v in extra.values()]
    whole = [c.dtype.kind in "biu" for c in columns]
    if any(w and np.abs(c).max(initial=0) >= 2**53 for w, c in zip(whole, columns, strict=True)):
        raise ValueError("an integer extra column holds values beyond 2**53 (not exact)")
    table = np.column_stack([t, poses, *(c.astype(float) for c in columns)])
    fmt = [f"%.{precision}f"] * len(COLUMNS) + ["%d" if w else f"%.{precision}f" for w in whole]
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", encoding="utf-8", newline="\n") as handle:
        for comment in comments:
            handle.write(f"# {comment}\n")
        handle.write(",".join([*COLUMNS, *extra]) + "\n")
        np.savetxt(handle, table, delimiter=",", fmt=fmt)


def resample(
    t: np.ndarray, values: np.ndarray, grid: np.ndarray, *, tolerance: float = 1e-6
) -> tuple[np.ndarray, bool]:
    """Bring samples onto a time grid.

    Where every grid time coincides with a sample time (within ``tolerance``), the samples
    are taken as they are; otherwise the signal is interpolated by a cubic spline
    (not-a-knot), which keeps it twice continuously differentiable.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times, strictly increasing.
    values : ndarray, shape (N, ...)
        Samples.
    grid : ndarray, shape (M,)
        Times wanted, within ``[t[0], t[-1]]``.
    tolerance : float
        Largest time difference, in seconds, still taken as the same instant.

    Returns
    -------
    resampled : ndarray, shape (M, ...)
        The values on the grid.
    interpolated : bool
        True if the values had to be interpolated.
    """
    t = np.asarray(t, dtype=float)
    grid = np.asarray(grid, dtype=float)
    if not np.all(np.isfinite(grid)) or (
        grid.min() < t[0] - tolerance or grid.max() > t[-1] + tolerance
    ):
        raise ValueError(
            f"grid {grid.min():g}..{grid.max():g} s reaches outside the samples "
            f"{t[0]:g}..{t[-1]:g} s"
        )
    nearest = np.clip(np.searchsorted(t, grid), 1, len(t) - 1)
    left_closer = np.abs(t[nearest - 1] - grid) < np.abs(t[nearest] - grid)
    nearest = np.where(left_closer, nearest - 1, nearest)
    if np.all(np.abs(t[nearest] - grid) <= tolerance):
        return np.asarray(values)[nearest].copy(), False
    if len(t) < 4:
        raise ValueError("at least 4 samples are needed to interpolate")
    spline = CubicSpline(t, values, axis=0)
    return spline(np.clip(grid, t[0], t[-1])), True


def uniform_window(
    recording: Recording, end: float, sample_time: float, samples: int
) -> tuple[np.ndarray, np.ndarray, bool]:
    """The last ``samples`` poses up to ``end`` on a uniform grid of ``sample_time``.

    Parameters
    ----------
    recording : Recording
        The recording.
    end : float
        Time of the last grid point (s), within the recording.
    sample_time : float
        Grid spacing (s).
    samples : int
        Number of grid points.

    Returns
    -------
    t : ndarray, shape (samples,)
        The grid, ending at ``end``.
    poses : ndarray, shape (samples, 6)
        The poses on it.
    resampled : bool
        True if the recording was not on this grid and had to be interpolated.

    Raises
    ------
    RecordingError
        If ``end`` lies outside the recording or there is not enough data before it.
    """
    t = recording.t
    tolerance = 1e-6
    if not math.isfinite(end) or end > t[-1] + tolerance or end < t[0] - tolerance:
        raise RecordingError(
            f"time {end:g} s is outside the recording ({t[0]:g} to {t[-1]:g} s)",
            path=recording.path,
        )
    grid = end - (samples - 1 - np.arange(samples)) * sample_time
    if grid[0] < t[0] - tolerance:
        have = math.floor((end - t[0]) / sample_time + 1e-6) + 1
        ms = 1e3 * sample_time
        raise RecordingError(
            f"recording has {have} samples ({have * sample_time:.6g} s at {ms:g} ms) up to "
            f"t={end:g} s; the fit window needs {samples} samples "
            f"({samples * sample_time:.6g} s at {ms:g} ms)",
            path=recording.path,
        )
    poses, resampled = resample(t, recording.poses, grid, tolerance=tolerance)
    return grid, poses, resampled
