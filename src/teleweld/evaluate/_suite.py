"""The evaluation suite: patterns × wobble levels × seeds, every method, one row per pair.

Each case synthesizes a weld (:func:`teleweld.motion.synthesize_weld`, default operator drift
and tremor, the case's wobble), activates the extrapolation at ``activation_s`` with a
``fit_window_s`` window, extrapolates ``horizon_s`` and scores the output with the metrics of
:mod:`teleweld.evaluate._metrics` against the truth at the activation sample.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from teleweld.evaluate._metrics import (
    SETTLE_S,
    activation_jump,
    activation_step_ratio,
    analyse_settled,
    excess_velocity_jump,
    path_speed_profile_error,
    shape_error,
    tremor_power_ratio,
    truth_at_activation,
)
from teleweld.evaluate._peers import PEERS, holtwinters_available
from teleweld.extrapolation import (
    CORE_METHODS,
    ExtrapolationError,
    ExtrapolationParams,
    Method,
    Model,
    make_method,
)
from teleweld.motion import OperatorModel, SyntheticWeld, standard_pattern, synthesize_weld

__all__ = [
    "SUITES",
    "Case",
    "SuiteConfig",
    "all_methods",
    "evaluate_model",
    "run_case",
    "run_suite",
    "suite_cases",
    "synthesize_case",
]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Case:
    """One synthetic weld of the suite.

    Attributes
    ----------
    pattern : str
        A kind of :func:`teleweld.motion.standard_pattern`.
    wobble_mm : float
        Wobble RMS per axis (mm).
    seed : int
        Seed of the weld.
    """

    pattern: str
    wobble_mm: float
    seed: int

    @property
    def label(self) -> str:
        """Short text for progress and figures."""
        return f"{self.pattern} wobble {self.wobble_mm:g} mm seed {self.seed}"


@dataclass(frozen=True)
class SuiteConfig:
    """Which cases a suite runs and how each is scored.

    Attributes
    ----------
    patterns : tuple of str
        Pattern kinds.
    wobbles_mm : tuple of float
        Wobble RMS levels (mm).
    seeds : int
        Seeds per (pattern, wobble): base seed, base seed + 1, …
    fit_window_s : float
        Fit window before activation (s).
    activation_s : float
        Activation instant in the synthesized weld (s).
    horizon_s : float
        Extrapolated time that is scored (s).
    settle_s : float
        Time after activation skipped by the period/shape metrics (the transition onto the
        model: the default's lasts at most 2 s).
    """

    patterns: tuple[str, ...]
    wobbles_mm: tuple[float, ...]
    seeds: int
    fit_window_s: float = 15.0
    activation_s: float = 30.0
    horizon_s: float = 30.0
    settle_s: float = SETTLE_S
    operator: dict[str, float] = field(default_factory=dict)


_ALL = ("line", "zigzag", "christmas-tree", "crescent", "circle")

SUITES: dict[str, SuiteConfig] = {
    "standard": SuiteConfig(_ALL, (0.0, 1.0, 2.5), 3),
    "quick": SuiteConfig(_ALL, (0.0, 1.0, 2.5), 1),
    "steady": SuiteConfig(
        _ALL,
        (0.0, 1.0, 2.5),
        3,
        operator={
            "period_drift": 0.0,
            "width_drift": 0.0,
            "direction_drift_deg": 0.0,
            "speed_drift": 0.0,
        },
    ),
    "smoke": SuiteConfig(("line", "christmas-tree"), (2.5,), 1, activation_s=16.0, horizon_s=12.0),
}
"""Named suites: ``standard`` (the report), ``quick`` (CI), ``steady`` (the standard cases
with an operator whose rhythm, width, speed and direction do not drift, so the truth at
activation is the whole window's: the period-accuracy track), ``smoke`` (the CLI test)."""


def suite_cases(config: SuiteConfig, seed: int = 0) -> list[Case]:
    """Every case of a suite, patterns outermost, seeds innermost.

    Parameters
    ----------
    config : SuiteConfig
        The suite.
    seed : int
        Base seed (non-negative).

    Returns
    -------
    list of Case
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return [
        Case(pattern, float(wobble), seed + s)
        for pattern in config.patterns
        for wobble in config.wobbles_mm
        for s in range(config.seeds)
    ]


def synthesize_case(case: Case, config: SuiteConfig, sample_time: float = 0.004) -> SyntheticWeld:
    """The synthetic weld of a case: activation + horizon seconds long."""
    operator = OperatorModel(**{**config.operator, "wobble_rms_mm": case.wobble_mm})
    return synthesize_weld(
        standard_pattern(case.pattern),
        operator,
        config.activation_s + config.horizon_s,
        sample_time=sample_time,
        seed=case.seed,
    )


def all_methods(params: ExtrapolationParams | None = None) -> dict[str, Method]:
    """Every core method (:data:`~teleweld.extrapolation.CORE_METHODS`) and every peer.

    Holt-Winters is left out, with a warning in the log, when statsmodels is missing.
    """
    methods: dict[str, Method] = {}
    for name in (*CORE_METHODS, *PEERS):
        if name == "holt-winters" and not holtwinters_available():
            _log.warning("holt-winters skipped: statsmodels is not installed")
            continue
        methods[name] = make_method(name, params)
    return methods


def evaluate_model(
    model: Model,
    weld: SyntheticWeld,
    activation_index: int,
    fit_window_samples: int,
    horizon_samples: int,
    settle_samples: int | None = None,
) -> dict[str, Any]:
    """Score a fitted model on a synthetic weld: every metric, as a flat dict.

    Parameters
    ----------
    model : Model
        Fitted on ``weld.poses`` up to and including ``activation_index``.
    weld : SyntheticWeld
        The weld with its truth.
    activation_index : int
        The activation sample.
    fit_window_samples : int
        Samples of the fit window (the input of the tremor ratio).
    horizon_samples : int
        Samples extrapolated after activation.
    settle_samples : int, optional
        Samples skipped by the period and shape metrics (default
        :data:`~teleweld.evaluate.SETTLE_S` at the weld's sample time); the output they read
        is the model over ``horizon_samples`` after them.

    Returns
    -------
    dict
        Keys: ``mode``, ``mode_<axis>``, ``decision_correct``, ``period_error_pct``,
        ``speed_error_pct``, ``width_error_pct``, ``shape_error_pct``,
        ``speed_profile_error_pct``, ``position_jump_mm``, ``velocity_jump_mm_s``,
        ``tremor_ratio``, and the measured and true values they come from. Errors that a
        line truth does not have are nan.
    """
    truth = truth_at_activation(weld, activation_index)
    T = weld.sample_time
    k = np.arange(horizon_samples + 1)
    out = model.horizon(k)
    measured = weld.poses[activation_index - fit_window_samples + 1 : activation_index + 1]
    p_jump, v_jump = activation_jump(measured, out, T)
    true_period = truth.period_s / T if truth.is_pattern else math.nan
    analysis = analyse_settled(
        model,
        horizon_samples + 1,
        T,
        settle_samples=settle_samples,
        fallback_period=true_period,
        fallback_direction_deg=truth.direction_deg,
    )
    summary = model.summary()
    row: dict[str, Any] = {
        "mode": model.mode,
        "decision_correct": (model.mode == "pattern") == truth.is_pattern,
        "position_jump_mm": p_jump,
        "velocity_jump_mm_s": v_jump,
        "activation_step_ratio": activation_step_ratio(measured, out),
        "model_period_s": model.period_s if model.period_s is not None else math.nan,
        "tremor_ratio": tremor_power_ratio(measured[:, 1:3], out[1:, 1:3], T),
        "true_period_s": truth.period_s if truth.is_pattern else math.nan,
        "true_width_mm": truth.width_mm,
        "true_speed_mm_s": truth.travel_speed_mm_s,
        "true_path_speed_mm_s": _mean_path_speed(truth),
        "velocity_jump_pct": 100.0 * v_jump / _mean_path_speed(truth),
        "velocity_jump_excess_mm_s": excess_velocity_jump(measured, out, T),
        "velocity_jump_excess_pct": 100.0
        * excess_velocity_jump(measured, out, T)
        / _mean_path_speed(truth),
        "measured_velocity_change_mm_s": _velocity_change(measured, T),
        "output_period_s": analysis.period_samples * T,
        "output_width_mm": analysis.lateral_ptp_mm,
        "output_speed_mm_s": analysis.travel_speed,
        "speed_error_pct": 100.0 * (analysis.travel_speed / truth.travel_speed_mm_s - 1.0)
        if truth.travel_speed_mm_s > 0
        else math.nan,
    }
    # The same two errors against the truth averaged over the fit window: what is left when
    # the operator's drift inside the window (which no method can know) is taken out.
    span = slice(activation_index - fit_window_samples + 1, activation_index + 1)
    mean_speed = float(np.mean(weld.travel_speed[span]))
    row["speed_error_window_pct"] = 100.0 * (analysis.travel_speed / mean_speed - 1.0)
    if truth.is_pattern:
        mean_period = 1.0 / float(np.mean(1.0 / weld.period[span]))
        row["period_error_window_pct"] = 100.0 * (analysis.period_samples * T / mean_period - 1.0)
    else:
        row["period_error_window_pct"] = math.nan
    for name, axis in summary.get("axes", {}).items():
        row[f"mode_{name}"] = axis.get("mode")
        row[f"residual_rms_{name}_mm"] = axis.get("residual_rms_mm")
    if truth.is_pattern:
        shape, shift = shape_error(analysis.period_yz, truth)
        row["period_error_pct"] = 100.0 * (analysis.period_samples * T / truth.period_s - 1.0)
        row["width_error_pct"] = 100.0 * (analysis.lateral_ptp_mm / truth.width_mm - 1.0)
        row["shape_error_pct"] = 100.0 * shape
        row["speed_profile_error_pct"] = 100.0 * path_speed_profile_error(
            analysis.period_speed, truth, shift
        )
    else:
        for key in (
            "period_error_pct",
            "width_error_pct",
            "shape_error_pct",
            "speed_profile_error_pct",
        ):
            row[key] = math.nan
    return row


def _mean_path_speed(truth: Any) -> float:
    """Mean path speed of the true motion (mm/s): weave and travel, or the travel alone."""
    if truth.is_pattern:
        return float(np.mean(truth.path_speed()))
    return float(truth.travel_speed_mm_s)


def _velocity_change(measured: np.ndarray, sample_time: float) -> float:
    """|v(N−1) − v(N−2)| of the measurement: the hand's own velocity change in one cycle.

    A perfectly continuous hand-over still shows about this much as a "velocity jump" by the
    harness's one-sided differences (the hand's acceleration, tremor included).
    """
    p = measured[-3:, :3]
    return float(np.linalg.norm(p[2] - 2 * p[1] + p[0]) / sample_time)


def run_case(
    case: Case, weld: SyntheticWeld, name: str, method: Method, config: SuiteConfig
) -> dict[str, Any]:
    """Fit one method on one case and score it; a fit that fails gives a row with ``error``."""
    T = method.params.sample_time
    ia = round(config.activation_s / T)
    window = method.params.fit_window_samples
    row: dict[str, Any] = {
        "pattern": case.pattern,
        "wobble_mm": case.wobble_mm,
        "seed": case.seed,
        "method": name,
        "error": "",
    }
    start = time.perf_counter()
    try:
        model = method.fit(weld.poses[: ia + 1])
    except ExtrapolationError as exc:
        row["fit_ms"] = 1e3 * (time.perf_counter() - start)
        row["error"] = str(exc)
        row["decision_correct"] = False
        # the row keeps the reason: the report lists it, the CLI once at the end
        _log.debug("%s on %s: %s", name, case.label, exc)
        return row
    row["fit_ms"] = 1e3 * (time.perf_counter() - start)
    row.update(
        evaluate_model(
            model,
            weld,
            ia,
            window,
            round(config.horizon_s / T),
            settle_samples=round(config.settle_s / T),
        )
    )
    return row


def run_suite(
    cases: Sequence[Case],
    methods: Mapping[str, Method],
    config: SuiteConfig,
    progress: Callable[[int, int, str], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every method on every case.

    Parameters
    ----------
    cases : sequence of Case
        From :func:`suite_cases`.
    methods : mapping of str to Method
        From :func:`all_methods`.
    config : SuiteConfig
        Window, activation, horizon.
    progress : callable, optional
        Called as ``progress(done, total, label)`` after each (case, method).

    Returns
    -------
    list of dict
        One row per case × method (see :func:`evaluate_model`).
    """
    if not methods:
        raise ValueError("methods must name at least one method")
    sample_times = {m.params.sample_time for m in methods.values()}
    if len(sample_times) != 1:
        raise ValueError(f"every method must share one sample time, got {sorted(sample_times)}")
    T = sample_times.pop()
    need = max(m.params.fit_window_s for m in methods.values())
    if config.activation_s < need:
        raise ValueError(
            f"activation_s ({config.activation_s:g} s) must leave the fit window "
            f"({need:g} s) before it"
        )
    rows: list[dict[str, Any]] = []
    total = len(cases) * len(methods)
    for case in cases:
        weld = synthesize_case(case, config, T)
        for name, method in methods.items():
            rows.append(run_case(case, weld, name, method, config))
            if progress is not None:
                progress(len(rows), total, f"{case.label}: {name}")
    return rows
