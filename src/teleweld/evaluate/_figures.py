"""Figures like the paper's (matplotlib, imported by each function that draws), from one case.

* Fig. 3 — the measured path in the y-z plane and y, z over time with the linear component.
* Fig. 4 — the ACF of each axis's residual: the probe lags, the candidates, the lags searched
  exhaustively and the chosen lag j* (the paper model's PeriodEstimate).
* Fig. 5 — the extrapolated path with the blend, and per axis the residual with the periodic
  spline g·S + o through its supporting points, continued past activation.
* Shapes — one period of every method's output against the true figure, phase-aligned.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from teleweld.evaluate._metrics import (
    align_periods,
    analyse_output,
    truth_at_activation,
)
from teleweld.evaluate._suite import Case, SuiteConfig, synthesize_case
from teleweld.extrapolation import (
    AXES,
    ExtrapolationModel,
    ExtrapolationParams,
    NoPatternError,
    acf_fft,
    fit_linear_direction,
    sampled_acf_period,
)
from teleweld.figures import path_and_time_axes, pyplot, save_figure
from teleweld.motion import SyntheticWeld

__all__ = ["plot_acf", "plot_measured", "plot_shapes", "plot_spline_fit", "write_figures"]

_MEASURED = "0.45"
_EXTRAP = "tab:red"


def _save(fig: Any, path: str | Path, title: str) -> Path:
    """Title, write and close ``fig`` (:func:`~teleweld.figures.save_figure`); the path."""
    save_figure(fig, path, title)
    return Path(path)


def _axes_row(rows: int, cols: int, figsize: tuple[float, float]) -> tuple[Any, np.ndarray]:
    """A constrained-layout figure of ``rows`` × ``cols`` axes, the axes as a flat array.

    Parameters
    ----------
    rows, cols : int
        The grid; one of them is 1.
    figsize : tuple of float
        Width and height (inches).

    Returns
    -------
    fig, axes
        The figure and its axes (at least one-dimensional, even for one axis).
    """
    fig, axes = pyplot().subplots(rows, cols, figsize=figsize)
    fig.set_layout_engine("constrained")
    return fig, np.atleast_1d(axes)


def plot_measured(t: np.ndarray, poses: np.ndarray, path: str | Path, *, title: str = "") -> Path:
    """Fig. 3: the measured path in the y-z plane (a), and y (b) and z (c) over time.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Times (s).
    poses : ndarray, shape (N, 6)
        Measured poses.
    path : str or Path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    sample_time = float(t[1] - t[0])
    fig, plane, time_axes = path_and_time_axes((12, 6), 1.6)
    plane.plot(poses[:, 1], poses[:, 2], color=_MEASURED, lw=0.7)
    plane.set_title("(a) path in the y-z plane")
    for row, (ax, name) in enumerate(zip(time_axes, ("y", "z"), strict=True)):
        y = poses[:, AXES.index(name)]
        line = fit_linear_direction(y, sample_time)
        k = np.arange(y.size) - (y.size - 1)
        ax.plot(t, y, color=_MEASURED, lw=0.7, label="measured")
        ax.plot(t, line.line(k), color="tab:blue", lw=1.0, label="linear component, Eq. (1)")
        ax.set_title(f"({'bc'[row]}) {name} over time")
    time_axes[0].legend(loc="best", fontsize="small")
    return _save(fig, path, title)


def plot_acf(
    window: np.ndarray,
    model: ExtrapolationModel,
    params: ExtrapolationParams,
    path: str | Path,
    *,
    title: str = "",
) -> Path:
    """Fig. 4: the ACF of each residual with its probes, candidates and chosen lag.

    Pattern axes show the model's own :class:`~teleweld.extrapolation.PeriodEstimate`; line
    axes have none, and show the sampled search run on their residual for reference.

    Parameters
    ----------
    window : ndarray, shape (N, 6)
        The fit window.
    model : ExtrapolationModel
        The paper model fitted on it.
    params : ExtrapolationParams
        Its parameters.
    path : str or Path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    T = params.sample_time
    fig, axes = _axes_row(len(model.axes), 1, (11, 3.4 * len(model.axes)))
    for ax, axis in zip(axes, model.axes, strict=True):
        residual = axis.linear.residual
        horizon = min(params.acf_horizon, residual.size - 1)
        psi = acf_fft(residual, horizon)
        estimate = axis.period
        note = ""
        if estimate is None:
            try:
                estimate = sampled_acf_period(
                    residual, horizon=horizon, probe_spacing=params.probe_spacing, sample_time=T
                )
                note = " (line axis: search shown for reference, not used)"
            except NoPatternError:
                note = " (line axis: no ACF peak)"
        ax.plot(np.arange(horizon + 1) * T, psi, color="0.7", lw=0.8, label="Ψ(j), all lags")
        if estimate is not None:
            ax.plot(
                estimate.probe_lags * T,
                estimate.probe_values,
                ".",
                color="tab:blue",
                ms=3,
                label=f"probes (every {params.probe_spacing} samples)",
            )
            cand = np.isin(estimate.probe_lags, estimate.candidate_lags)
            ax.plot(
                estimate.probe_lags[cand] * T,
                estimate.probe_values[cand],
                "o",
                mfc="none",
                color="tab:orange",
                ms=7,
                label="candidates",
            )
            if estimate.search_lags.size:
                ax.axvspan(
                    estimate.search_lags[0] * T,
                    estimate.search_lags[-1] * T,
                    color="tab:green",
                    alpha=0.2,
                    label="exhaustive search",
                )
            ax.axvline(
                estimate.lag * T,
                color="tab:red",
                lw=1.0,
                label=f"chosen lag j*T = {estimate.period_s:.3f} s",
            )
        ax.set_title(f"ACF of r_{axis.name} — axis mode {axis.mode}{note}")
        ax.set_xlabel("lag jT / s")
        ax.set_ylabel("Ψ / mm²")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    return _save(fig, path, title)


def plot_spline_fit(
    window: np.ndarray,
    model: ExtrapolationModel,
    truth_future: np.ndarray,
    path: str | Path,
    *,
    show_s: float = 6.0,
    title: str = "",
) -> Path:
    """Fig. 5: the extrapolated path (a) and the spline over each residual (b, c).

    Parameters
    ----------
    window : ndarray, shape (N, 6)
        The fit window, the last row at activation.
    model : ExtrapolationModel
        The paper model fitted on it.
    truth_future : ndarray, shape (M, 6)
        The true (intended) motion after activation, from k = 0 (drawn dashed).
    path : str or Path
        PNG to write.
    show_s : float
        Seconds shown before and after activation.
    title : str
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    T = model.sample_time
    n = window.shape[0]
    show = round(show_s / T)
    k_after = np.arange(show + 1)
    out = model.horizon(k_after)
    t_before = (np.arange(n) - (n - 1)) * T
    fig = pyplot().figure(figsize=(13, 3.3 * len(model.axes)), layout="constrained")
    grid = fig.add_gridspec(len(model.axes), 2, width_ratios=(1, 2.2))
    plane = fig.add_subplot(grid[:, 0])
    last = slice(n - show, n)
    plane.plot(window[last, 1], window[last, 2], color=_MEASURED, lw=0.7, label="measured")
    plane.plot(
        truth_future[: show + 1, 1],
        truth_future[: show + 1, 2],
        color="tab:green",
        lw=0.8,
        ls="--",
        label="true intent after activation",
    )
    plane.plot(out[:, 1], out[:, 2], color=_EXTRAP, lw=1.0, label="extrapolated, Eq. (19)")
    plane.plot(window[-1, 1], window[-1, 2], "ko", ms=4, label="activation")
    plane.set_aspect("equal", adjustable="datalim")
    plane.set_xlabel("y / mm")
    plane.set_ylabel("z / mm")
    plane.set_title("(a) extrapolated path, Eq. (19), with the blend ε_k")
    plane.legend(loc="best", fontsize="small")
    for row, axis in enumerate(model.axes, start=1):
        ax = fig.add_subplot(grid[row - 1, 1])
        residual = axis.linear.residual
        ax.plot(t_before[last], residual[last], color=_MEASURED, lw=0.7, label=f"r_{axis.name}")
        trend = axis.linear.line(k_after)
        ax.plot(
            k_after * T,
            out[:, AXES.index(axis.name)] - trend,
            color=_EXTRAP,
            lw=1.0,
            label="extrapolated residual (with blend)",
        )
        if axis.spline is not None:
            k_before = np.arange(n - show, n) - (n - 1)
            ax.plot(
                k_before * T,
                axis.gain * axis.spline(k_before) + axis.offset_mm,
                color="tab:blue",
                lw=0.9,
                label="g·S + o over the window",
            )
            if axis.support_positions is not None:  # a spline; a harmonic shape has none
                pos = np.asarray(axis.support_positions)
                knots = axis.gain * axis.spline.a + axis.offset_mm
                ax.plot((pos - (n - 1)) * T, knots, "s", color="tab:blue", ms=5, label="supports")
        ax.axvline(0.0, color="k", lw=0.8, ls="--")
        ax.set_title(f"({'bc'[row - 1]}) residual r_{axis.name} — {axis.mode}")
        ax.set_xlabel("t − T_activation / s")
        ax.set_ylabel(f"r_{axis.name} / mm")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize="small", ncols=2)
    return _save(fig, path, title)


def plot_shapes(
    outputs: Mapping[str, np.ndarray],
    weld: SyntheticWeld,
    activation_index: int,
    path: str | Path,
    *,
    settle_samples: int | None = None,
    title: str = "",
) -> Path:
    """One output period of each method against the true figure, phase-aligned (y-z).

    Parameters
    ----------
    outputs : mapping of str to ndarray, shape (M, 6)
        Each method's output from k = 0.
    weld : SyntheticWeld
        The weld (a pattern).
    activation_index : int
        The activation sample.
    path : str or Path
        PNG to write.
    settle_samples : int, optional
        Samples skipped after activation (default :data:`~teleweld.evaluate.SETTLE_S`).
    title : str
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    truth = truth_at_activation(weld, activation_index)
    T = weld.sample_time
    true_fig = truth.figure()
    cols = len(outputs)
    fig, axes = _axes_row(1, cols, (3.3 * cols, 3.8))
    for ax, (name, out) in zip(axes, outputs.items(), strict=True):
        a = analyse_output(
            out[:, 1:3],
            T,
            settle_samples=settle_samples,
            fallback_period=truth.period_s / T,
            fallback_direction_deg=truth.direction_deg,
        )
        shift, rms = align_periods(a.period_yz, true_fig)
        aligned = np.roll(a.period_yz - a.period_yz.mean(axis=0), -round(shift), axis=0)
        ax.plot(*np.vstack([true_fig, true_fig[:1]]).T, color="tab:green", lw=1.2, label="truth")
        ax.plot(*np.vstack([aligned, aligned[:1]]).T, color=_EXTRAP, lw=1.0, label="output")
        ax.set_title(f"{name}: {100 * rms / truth.width_mm:.1f} % of width", fontsize="medium")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("y / mm")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("z / mm")
    axes[0].legend(loc="best", fontsize="small")
    return _save(fig, path, title)


def write_figures(
    case: Case,
    config: SuiteConfig,
    methods: Mapping[str, object],
    out_dir: str | Path,
) -> list[tuple[str, str]]:
    """Draw Fig. 3, 4, 5 (paper model) and the shape comparison for one case.

    Parameters
    ----------
    case : Case
        The case drawn (a pattern, e.g. the Christmas tree).
    config : SuiteConfig
        Window, activation and horizon.
    methods : mapping of str to Method
        Every method; ``"paper"`` draws Fig. 4 and 5, all draw the shapes.
    out_dir : str or Path
        Directory for the PNGs.

    Returns
    -------
    list of (file name, caption)
    """
    if "paper" not in methods:
        raise ValueError("methods must include 'paper' to draw Fig. 4 and 5")
    out = Path(out_dir)
    paper = methods["paper"]
    params = paper.params  # type: ignore[attr-defined]
    T = params.sample_time
    weld = synthesize_case(case, config, T)
    ia = round(config.activation_s / T)
    n = params.fit_window_samples
    window = weld.poses[ia - n + 1 : ia + 1]
    t_window = weld.t[ia - n + 1 : ia + 1]
    model = paper.fit(weld.poses[: ia + 1])  # type: ignore[attr-defined]
    label = case.label
    figures = []
    plot_measured(t_window, window, out / "fig3_measured.png", title=f"Fig. 3 — {label}")
    figures.append(("fig3_measured.png", f"Fig. 3: measured motion over the fit window, {label}"))
    plot_acf(window, model, params, out / "fig4_acf.png", title=f"Fig. 4 — paper, {label}")
    figures.append(("fig4_acf.png", "Fig. 4: ACF of the residuals with probes, candidates, j*"))
    plot_spline_fit(
        window, model, weld.truth[ia:], out / "fig5_spline.png", title=f"Fig. 5 — paper, {label}"
    )
    figures.append(("fig5_spline.png", "Fig. 5: extrapolated path and the spline per axis"))
    k = np.arange(round((config.settle_s + config.horizon_s) / T) + 1)
    outputs = {
        name: m.fit(weld.poses[: ia + 1]).horizon(k)  # type: ignore[attr-defined]
        for name, m in methods.items()
    }
    plot_shapes(
        outputs,
        weld,
        ia,
        out / "fig_shapes.png",
        settle_samples=round(config.settle_s / T),
        title=f"One extrapolated period against the true figure — {label}",
    )
    figures.append(("fig_shapes.png", "One output period per method against the true figure"))
    return figures
