"""Figures drawn with matplotlib (Agg, imported on first use): no display is needed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_extrapolation", "pyplot"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend, imported on first use.

    Importing teleweld never pays for plotting.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_extrapolation(
    t_measured: np.ndarray,
    measured: np.ndarray,
    t_extrapolated: np.ndarray,
    extrapolated: np.ndarray,
    path: str | Path,
    *,
    title: str = "",
) -> None:
    """Draw a measured window and its extrapolation: the y-z plane and y, z over time.

    Parameters
    ----------
    t_measured : ndarray, shape (N,)
        Times of the measured window (s).
    measured : ndarray, shape (N, 6)
        The measured poses.
    t_extrapolated : ndarray, shape (M,)
        Times of the extrapolation (s).
    extrapolated : ndarray, shape (M, 6)
        The extrapolated poses.
    path : str or Path
        PNG file to write.
    title : str
        Figure title.
    """
    plt = pyplot()
    fig = plt.figure(figsize=(12, 6.5), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1, 1.6))
    plane = fig.add_subplot(grid[:, 0])
    plane.plot(measured[:, 1], measured[:, 2], color="0.45", lw=0.8, label="measured")
    plane.plot(
        extrapolated[:, 1], extrapolated[:, 2], color="tab:red", lw=1.0, label="extrapolated"
    )
    plane.plot(measured[-1, 1], measured[-1, 2], "ko", ms=5, label="activation")
    plane.set_xlabel("y / mm")
    plane.set_ylabel("z / mm")
    plane.set_aspect("equal", adjustable="datalim")
    plane.set_title("path in the y-z plane")
    plane.legend(loc="best", fontsize="small")
    for row, (index, name) in enumerate(((1, "y"), (2, "z"))):
        ax = fig.add_subplot(grid[row, 1])
        ax.plot(t_measured, measured[:, index], color="0.45", lw=0.8, label="measured")
        ax.plot(
            t_extrapolated, extrapolated[:, index], color="tab:red", lw=0.9, label="extrapolated"
        )
        ax.axvline(t_measured[-1], color="k", lw=0.8, ls="--")
        ax.set_ylabel(f"{name} / mm")
        ax.grid(alpha=0.3)
        if row == 1:
            ax.set_xlabel("t / s")
        else:
            ax.legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
