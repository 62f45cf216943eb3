"""Session output: the commanded trajectory as CSV and a figure like the paper's Fig. 8."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from teleweld.figures import path_and_time_axes, save_figure
from teleweld.recording import COLUMNS
from teleweld.session._run import SessionResult

__all__ = [
    "STATE_COLOURS",
    "plot_session",
    "seam_coordinates",
    "tracked_hand",
    "write_session_csv",
]

STATE_COLOURS: dict[str, str] = {
    "tracking": "#1f77b4",
    "extrapolating": "#d62728",
    "resuming": "#ff7f0e",
}
"""Colour of each controller state, in figures and in the GUI."""


def write_session_csv(result: SessionResult, path: str | Path) -> None:
    """Write the commanded trajectory with the state and the hand pose of every cycle.

    Columns: ``t,x,y,z,a,b,c`` (the command, readable by ``teleweld extrapolate``),
    ``state``, then ``hand_x … hand_c`` (empty where the input was lost).
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    hand_columns = [f"hand_{c}" for c in COLUMNS[1:]]
    with out.open("w", encoding="utf-8", newline="\n") as handle:
        handle.write("# teleweld session: commanded pose (robot frame), state, hand pose\n")
        handle.write(",".join([*COLUMNS, "state", *hand_columns]) + "\n")
        for i in range(result.t.size):
            command = ",".join(f"{v:.4f}" for v in result.command[i])
            hand = ",".join("" if not np.isfinite(v) else f"{v:.4f}" for v in result.hand[i])
            handle.write(f"{result.t[i]:.3f},{command},{result.state[i]},{hand}\n")


def seam_coordinates(
    yz: np.ndarray, sample_time: float, window_s: float = 1.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A y-z path along and across its seam, so that a narrow weave fills a plot.

    The seam's direction is the one from the mean of the first ``window_s`` of the path to
    the mean of its last ``window_s`` (a weave averages out over whole periods); ``along``
    is the projection on it from the first mean, ``across`` the projection on its normal
    (the direction turned +90°).

    Parameters
    ----------
    yz : ndarray, shape (n, 2)
        The path (NaN rows are ignored for the direction).
    sample_time : float
        Time between rows (s).
    window_s : float
        Length of the start and end windows (s).

    Returns
    -------
    along, across : ndarray, shape (n,)
        Seam coordinates (mm).
    direction : ndarray, shape (2,)
        The seam's unit direction in (y, z); (1, 0) when the path travels less than 1 mm.
    origin : ndarray, shape (2,)
        The mean of the first window (where ``along`` and ``across`` are 0).
    """
    yz = np.asarray(yz, dtype=float)
    finite = yz[np.all(np.isfinite(yz), axis=1)]
    if finite.shape[0] == 0:
        nan = np.full(len(yz), np.nan)
        return nan, nan.copy(), np.array([1.0, 0.0]), np.zeros(2)
    k = max(1, min(len(finite) // 2, round(window_s / sample_time)))
    start, end = finite[:k].mean(axis=0), finite[-k:].mean(axis=0)
    direction = end - start
    length = float(np.hypot(*direction))
    direction = direction / length if length >= 1.0 else np.array([1.0, 0.0])
    normal = np.array([-direction[1], direction[0]])
    return (yz - start) @ direction, (yz - start) @ normal, direction, start


def tracked_hand(result: SessionResult) -> np.ndarray:
    """The hand's positions where the robot put them while it first tracked the hand.

    The hand lives in the input box's frame, the command in the robot's; while tracking, the
    command is the hand plus a constant offset (Eq. 21), which the controller takes as the
    robot rejoins the live hand, a few cycles after its first pose (so the first sample's
    offset is not it). The offset is the median of command − hand over the first tracking
    section; the hand plus it is where the robot would be had it followed the hand all
    along. Orientations are left as they are.

    Parameters
    ----------
    result : SessionResult
        The session.

    Returns
    -------
    ndarray, shape (N, 6)
        The hand with x, y, z shifted by that offset (NaN rows stay NaN); unshifted when
        no tracking cycle had a hand.
    """
    hand = result.hand.copy()
    live = np.all(np.isfinite(hand[:, :3]), axis=1)
    for section in result.sections():
        rows = np.flatnonzero(live[section["start"] : section["end"]]) + section["start"]
        if section["state"] == "tracking" and rows.size:
            offset = np.median(result.command[rows, :3] - hand[rows, :3], axis=0)
            hand[:, :3] += offset
            break
    return hand


def plot_session(result: SessionResult, path: str | Path, *, title: str = "") -> None:
    """Draw the session like the paper's Fig. 8: the path coloured by state, y and z over time.

    The hand is drawn where the robot would be had it followed it (:func:`tracked_hand`).

    Parameters
    ----------
    result : SessionResult
        The session.
    path : str or Path
        PNG file to write.
    title : str
        Figure title.
    """
    fig, plane, axes = path_and_time_axes((13, 7), 1.7)
    result = dataclasses.replace(result, hand=tracked_hand(result))
    finite = np.all(np.isfinite(result.hand), axis=1)
    sections = result.sections()
    _seam_panel(plane, result, sections, finite)
    numerals = ["I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX", "X"]
    for row, (ax, index) in enumerate(zip(axes, (1, 2), strict=True)):
        ax.plot(result.t[finite], result.hand[finite, index], color="0.75", lw=0.6, label="hand")
        for number, section in enumerate(sections):
            sl = slice(section["start"], section["end"])
            colour = STATE_COLOURS.get(section["state"], "k")
            ax.plot(result.t[sl], result.command[sl, index], color=colour, lw=0.8)
            ax.axvspan(section["start_s"], section["end_s"], color=colour, alpha=0.06)
            if row == 0 and number < len(numerals):
                ax.text(
                    0.5 * (section["start_s"] + section["end_s"]),
                    1.01,
                    numerals[number],
                    transform=ax.get_xaxis_transform(),
                    ha="center",
                    va="bottom",
                    fontsize="small",
                )
    save_figure(fig, path, title)


def _seam_panel(plane: Any, result: SessionResult, sections: list, finite: np.ndarray) -> None:
    """The path along and across the seam (the weave fills it), the whole y-z as an inset."""
    along, across, direction, origin = seam_coordinates(result.command[:, 1:3], result.sample_time)
    hand = result.hand[:, 1:3] - origin
    normal = np.array([-direction[1], direction[0]])
    plane.set_aspect("auto")
    plane.plot(hand[finite] @ direction, hand[finite] @ normal, color="0.75", lw=0.6, label="hand")
    inset = plane.inset_axes((0.58, 0.66, 0.4, 0.32))
    inset.plot(result.hand[finite, 1], result.hand[finite, 2], color="0.8", lw=0.4)
    for number, section in enumerate(sections, start=1):
        sl = slice(section["start"], section["end"])
        colour = STATE_COLOURS.get(section["state"], "k")
        label = (
            section["state"]
            if section["state"] not in [s["state"] for s in sections[: number - 1]]
            else None
        )
        plane.plot(along[sl], across[sl], color=colour, lw=0.9, label=label)
        inset.plot(result.command[sl, 1], result.command[sl, 2], color=colour, lw=0.6)
    low, high = plane.get_ylim()
    plane.set_ylim(low, high + 1.2 * (high - low))  # room for the inset above the weave
    inset.set_aspect("equal", adjustable="datalim")
    inset.set_title("whole seam, y-z (mm)", fontsize="x-small")
    inset.tick_params(labelsize="x-small")
    angle = float(np.degrees(np.arctan2(direction[1], direction[0])))
    plane.set_xlabel(f"along the seam / mm (y-z direction {angle:.0f}°)")
    plane.set_ylabel("across the seam / mm")
    plane.set_title("robot path along the seam")
    plane.legend(loc="upper left", fontsize="small")
