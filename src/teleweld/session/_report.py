"""Session output: the commanded trajectory as CSV and a figure like the paper's Fig. 8."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from teleweld.figures import path_and_time_axes, save_figure
from teleweld.recording import COLUMNS
from teleweld.session._run import SessionResult

__all__ = ["STATE_COLOURS", "plot_session", "write_session_csv"]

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


def plot_session(result: SessionResult, path: str | Path, *, title: str = "") -> None:
    """Draw the session like the paper's Fig. 8: the path coloured by state, y and z over time.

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
    finite = np.all(np.isfinite(result.hand), axis=1)
    plane.plot(result.hand[finite, 1], result.hand[finite, 2], color="0.75", lw=0.6, label="hand")
    sections = result.sections()
    for number, section in enumerate(sections, start=1):
        sl = slice(section["start"], section["end"])
        colour = STATE_COLOURS.get(section["state"], "k")
        label = (
            section["state"]
            if section["state"] not in [s["state"] for s in sections[: number - 1]]
            else None
        )
        plane.plot(result.command[sl, 1], result.command[sl, 2], color=colour, lw=0.9, label=label)
    plane.set_title("robot path in the y-z plane")
    plane.legend(loc="best", fontsize="small")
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
