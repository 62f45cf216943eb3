"""Figures drawn with matplotlib (Agg, imported on first use): no display is needed."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["path_and_time_axes", "plot_extrapolation", "pyplot", "save_figure"]


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend, imported on first use.

    Importing teleweld never pays for plotting.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def path_and_time_axes(figsize: tuple[float, float], ratio: float) -> tuple[Any, Any, list[Any]]:
    """A figure with the y-z path on the left and y, z over time on the right.

    Returns
    -------
    fig, plane, axes
        The figure, the y-z axes (labelled, equal aspect) and the y and z time axes
        (labelled, gridded; the lower one carries the time label).
    """
    fig = pyplot().figure(figsize=figsize, layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1, ratio))
    plane = fig.add_subplot(grid[:, 0])
    plane.set_xlabel("y / mm")
    plane.set_ylabel("z / mm")
    plane.set_aspect("equal", adjustable="datalim")
    axes = []
    for row, name in enumerate(("y", "z")):
        ax = fig.add_subplot(grid[row, 1])
        ax.set_ylabel(f"{name} / mm")
        ax.grid(alpha=0.3)
        axes.append(ax)
    axes[1].set_xlabel("t / s")
    return fig, plane, axes


def save_figure(fig: Any, path: str | Path, title: str = "") -> None:
    """Give ``fig`` its title, write it as a PNG (creating the folder) and close it."""
    if title:
        fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    pyplot().close(fig)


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
    fig, plane, axes = path_and_time_axes((12, 6.5), 1.6)
    plane.plot(measured[:, 1], measured[:, 2], color="0.45", lw=0.8, label="measured")
    plane.plot(
        extrapolated[:, 1], extrapolated[:, 2], color="tab:red", lw=1.0, label="extrapolated"
    )
    plane.plot(measured[-1, 1], measured[-1, 2], "ko", ms=5, label="activation")
    plane.set_title("path in the y-z plane")
    plane.legend(loc="best", fontsize="small")
    for ax, index in zip(axes, (1, 2), strict=True):
        ax.plot(t_measured, measured[:, index], color="0.45", lw=0.8, label="measured")
        ax.plot(
            t_extrapolated, extrapolated[:, index], color="tab:red", lw=0.9, label="extrapolated"
        )
        ax.axvline(t_measured[-1], color="k", lw=0.8, ls="--")
    axes[0].legend(loc="best", fontsize="small")
    save_figure(fig, path, title)
