"""Figures of the real track: each source's first pattern case, continuation and shapes."""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from teleweld.evaluate._metrics import (
    PHASE_POINTS,
    align_periods,
    analyse_settled,
)
from teleweld.evaluate._real_cases import RealCase
from teleweld.evaluate._real_track import RealTrack, truth_of
from teleweld.extrapolation import ExtrapolationError, Method

__all__ = ["write_real_figures"]


def write_real_figures(
    track: RealTrack, methods: Mapping[str, Method], out_dir: str | Path
) -> list[tuple[str, str]]:
    """Draw the first pattern case of each source: continuation and folded shapes per method.

    Returns
    -------
    list of (file name, caption)
    """
    import matplotlib.pyplot as plt  # here, not at import: the library never pays for it

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    drawn: list[tuple[str, str]] = []
    picked: dict[str, RealCase] = {}
    for c in track.cases:
        if c.kind == "pattern":
            picked.setdefault(c.source, c)
    for case in picked.values():
        drawn += _draw_case(case, methods, out, plt)
    return drawn


def _draw_case(
    case: RealCase, methods: Mapping[str, Method], out: Path, plt: Any
) -> list[tuple[str, str]]:
    slug = "".join(ch if ch.isalnum() else "_" for ch in case.name).strip("_").lower()
    T = case.sample_time
    truth = truth_of(case)
    ia = case.activation_index
    cont = case.continuation
    k = np.arange(cont.shape[0] + 1)
    fig, axes = plt.subplots(len(methods), 1, figsize=(11, 2.2 * len(methods)), sharex=True)
    fig2, axes2 = plt.subplots(1, len(methods), figsize=(3.2 * len(methods), 3.4))
    before = case.poses[max(0, ia - round(4.0 / T)) : ia + 1]
    t_before = (np.arange(before.shape[0]) - (before.shape[0] - 1)) * T
    for ax, ax2, (name, method) in zip(
        np.atleast_1d(axes), np.atleast_1d(axes2), methods.items(), strict=True
    ):
        ax.plot(t_before, before[:, 1], color="0.5", lw=0.8, label="measured (fit)")
        ax.plot(k[1:] * T, cont[:, 1], color="k", lw=0.8, label="what the person did next")
        ax2.plot(truth.shape[:, 0], truth.shape[:, 1], "k", lw=1.5, label="continuation (folded)")
        try:
            model = method.fit(case.poses[: ia + 1])
        except ExtrapolationError as exc:
            ax.set_title(f"{name}: failed ({exc})", fontsize=8)
            continue
        y = model.horizon(k)
        ax.plot(k * T, y[:, 1], color="tab:red", lw=0.9, label=name)
        ax.set_ylabel("y (mm)")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
        # the output the score reads (score_real): the model over as many samples after
        # settling as the continuation has, not the continuation's span minus the settling
        analysis = analyse_settled(model, k.size, T, fallback_period=truth.period_samples)
        shift, _ = align_periods(analysis.period_yz, truth.shape)
        idx = (np.arange(PHASE_POINTS) + shift) % PHASE_POINTS
        pos = np.column_stack(
            [
                np.interp(idx, np.arange(PHASE_POINTS + 1), np.append(c, c[0]))
                for c in analysis.period_yz.T
            ]
        )
        pos -= pos.mean(axis=0)
        ax2.plot(pos[:, 0], pos[:, 1], color="tab:red", lw=1.0, label=name)
        ax2.set_title(f"{name}: P {analysis.period_samples * T:.3f} s", fontsize=9)
        ax2.set_aspect("equal", adjustable="datalim")
        ax2.set_xlabel("y (mm)")
    np.atleast_1d(axes)[-1].set_xlabel("time from activation (s)")
    title = f"{case.name}: extrapolation against the continuation ({case.shaping})"
    fig.suptitle(textwrap.fill(title, 150), fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"real_continuation_{slug}.png", dpi=90)
    np.atleast_1d(axes2)[0].set_ylabel("z (mm)")
    np.atleast_1d(axes2)[0].legend(fontsize=7)
    fig2.suptitle(
        f"{case.name}: one output period, phase-aligned, against the continuation's mean period "
        f"(P {truth.period_samples * T:.3f} s)",
        fontsize=8,
    )
    fig2.tight_layout()
    fig2.savefig(out / f"real_shapes_{slug}.png", dpi=90)
    plt.close(fig)
    plt.close(fig2)
    return [
        (
            f"real_continuation_{slug}.png",
            f"{case.name}: y of each method against what the person did next",
        ),
        (
            f"real_shapes_{slug}.png",
            f"{case.name}: one period of each method against the folded continuation",
        ),
    ]
