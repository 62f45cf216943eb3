"""Cost of the extrapolation: the fit at the footswitch press and one sample per 4 ms cycle.

A 15 s fit window at 250 Hz (3750 samples) of a seeded Christmas-tree-like closed-form weld:

    lateral y = 6 sin(2πt/1.3) + 1.5 sin(4πt/1.3 + 0.3) + tremor
    travel  z = 1.5 t + 1.2 cos(4πt/1.3) + tremor

with white Gaussian tremor of RMS 0.5 mm (y is a pattern, z a line at the paper's 3 mm
threshold) and of RMS 2.5 mm. At 2.5 mm the travel axis's residual RMS is still only
sqrt(1.2²/2 + 2.5²) ≈ 2.64 mm, so that variant lowers the tremor threshold to 2.0 mm to send
both axes through the period search (the most expensive fit).

Measured, each as median and p99 over many runs with time.perf_counter_ns and the garbage
collector disabled, after a warm-up:

- the whole fit, ``paper_method().fit(poses)`` (sampled ACF, the baseline), against the same
  Extrapolator with ``FullACFPeriod("direct")`` and ``FullACFPeriod("fft")``, the former
  default (``acf_spline_method``), the default (``teleweld_method``, cross-validated
  period and harmonics, shape along the rhythm's phase) and the default with the shape on the
  clock (``phase_tracked=False``, the default before phase tracking), interleaved run by
  run so that the ratios compare like with like;
- the period search alone on the lateral residual;
- one sample, ``model.sample_into(k, out)``, timed in batches of 1000 calls, for the paper's
  model and the default's (Fourier shape and quintic transition);
- a 30 s horizon, ``model.horizon(k)``.

Run: ``.venv/bin/python benchmarks/bench_extrapolation.py`` (about 20 s).
"""

from __future__ import annotations

import gc
import math
import os
import platform
import time
from collections.abc import Callable

import numpy as np

from teleweld.extrapolation import (
    ExtrapolationParams,
    Extrapolator,
    FullACFPeriod,
    TeleweldParams,
    acf_direct,
    acf_fft,
    acf_spline_method,
    fit_linear_direction,
    highest_acf_peak,
    paper_method,
    sampled_acf_period,
    teleweld_method,
)

FIT_RUNS = 300  # per method and variant (>= 300)
PERIOD_RUNS = 1000
SAMPLE_BATCHES = 500  # of SAMPLE_BATCH calls each (>= 200)
SAMPLE_BATCH = 1000
HORIZON_RUNS = 500
WARMUP = 20

FIT_TARGET_MS = 1.0  # whole fit, median
SAMPLE_TARGET_US = 5.0  # one sample, median

WEAVE_PERIOD_S = 1.3


def christmas_tree(tremor_rms_mm: float, params: ExtrapolationParams, seed: int) -> np.ndarray:
    """Poses (N, 6) over one fit window, the last row at activation."""
    rng = np.random.default_rng(seed)
    n = params.fit_window_samples
    t = np.arange(n) * params.sample_time
    w = 2 * math.pi / WEAVE_PERIOD_S
    poses = np.zeros((n, 6))
    poses[:, 0] = 12.0
    poses[:, 1] = 6 * np.sin(w * t) + 1.5 * np.sin(2 * w * t + 0.3)
    poses[:, 2] = 1.5 * t + 1.2 * np.cos(2 * w * t)
    poses[:, 1:3] += rng.normal(0.0, tremor_rms_mm, size=(n, 2))
    poses[:, 3:] = (10.0, -5.0, 90.0)
    return poses


def timed(fn: Callable[[], object]) -> int:
    start = time.perf_counter_ns()
    fn()
    return time.perf_counter_ns() - start


def interleaved(fns: dict[str, Callable[[], object]], runs: int) -> dict[str, np.ndarray]:
    """Time each function once per round, rotating the order; ns per call."""
    names = list(fns)
    for _ in range(WARMUP):
        for name in names:
            fns[name]()
    out: dict[str, list[int]] = {name: [] for name in names}
    gc.collect()
    gc.disable()
    try:
        for i in range(runs):
            shift = i % len(names)
            for name in names[shift:] + names[:shift]:
                out[name].append(timed(fns[name]))
    finally:
        gc.enable()
    return {name: np.asarray(v, dtype=float) for name, v in out.items()}


def batched(fn: Callable[[float, np.ndarray], None], batches: int) -> np.ndarray:
    """ns per call of fn(k, out), from batches of SAMPLE_BATCH calls over a 30 s horizon."""
    ks = [float(k) for k in np.linspace(1, 7500, SAMPLE_BATCH)]
    out = np.empty(6)
    for k in ks[:WARMUP]:
        fn(k, out)
    per_call: list[float] = []
    gc.collect()
    gc.disable()
    try:
        for _ in range(batches):
            start = time.perf_counter_ns()
            for k in ks:
                fn(k, out)
            per_call.append((time.perf_counter_ns() - start) / SAMPLE_BATCH)
    finally:
        gc.enable()
    return np.asarray(per_call)


def stats(ns: np.ndarray) -> tuple[float, float]:
    return float(np.median(ns)), float(np.percentile(ns, 99))


def row(label: str, ns: np.ndarray, unit: str, baseline: np.ndarray | None = None) -> str:
    scale = {"ms": 1e6, "us": 1e3}[unit]
    median, p99 = stats(ns)
    ratio = ""
    if baseline is not None:
        ratio = f"{median / np.median(baseline):8.2f}x"
    return f"  {label:<44}{median / scale:10.3f}{p99 / scale:10.3f} {unit:<3}{ratio}"


def verdict(value: float, target: float) -> str:
    return "PASS" if value <= target else "MISS"


HEADER = f"  {'':<44}{'median':>10}{'p99':>10}     vs sampled"


def noop(k: float, out: np.ndarray) -> None:
    pass


def bench_variant(title: str, tremor: float, params: ExtrapolationParams, seed: int) -> str:
    """Print the table of one variant; return its target verdicts."""
    poses = christmas_tree(tremor, params, seed)
    sampled = paper_method(params)
    direct = Extrapolator(params, period=FullACFPeriod("direct"))
    fft = Extrapolator(params, period=FullACFPeriod("fft"))
    improved = teleweld_method(params)
    on_clock = teleweld_method(params, settings=TeleweldParams(phase_tracked=False))
    former = acf_spline_method(params)
    models = {name: m.fit(poses) for name, m in (("s", sampled), ("d", direct), ("f", fft))}
    model = models["s"]
    print()
    print(f"== {title}: modes " + ", ".join(f"{a.name} {a.mode}" for a in model.axes))
    for axis in model.axes:
        if axis.period is not None:
            lags = [int(models[key].axis(axis.name).period.lag) for key in "sdf"]
            print(
                f"   {axis.name}: period {axis.period.period_s:.3f} s (true "
                f"{WEAVE_PERIOD_S if axis.name == 'y' else WEAVE_PERIOD_S / 2:g} s); lag "
                f"sampled/direct/fft {lags[0]}/{lags[1]}/{lags[2]} samples"
            )

    fits = interleaved(
        {
            "sampled": lambda: sampled.fit(poses),
            "direct": lambda: direct.fit(poses),
            "fft": lambda: fft.fit(poses),
            "acf-spline": lambda: former.fit(poses),
            "teleweld": lambda: improved.fit(poses),
            "on-clock": lambda: on_clock.fit(poses),
        },
        FIT_RUNS,
    )
    print(HEADER)
    print(row("fit, sampled ACF (paper_method)", fits["sampled"], "ms"))
    print(row("fit, FullACFPeriod('direct')", fits["direct"], "ms", fits["sampled"]))
    print(row("fit, FullACFPeriod('fft')", fits["fft"], "ms", fits["sampled"]))
    print(row("fit, acf_spline_method (former default)", fits["acf-spline"], "ms", fits["sampled"]))
    print(row("fit, teleweld_method (default)", fits["teleweld"], "ms", fits["sampled"]))
    print(row("fit, default without phase tracking", fits["on-clock"], "ms", fits["sampled"]))
    tracked = np.median(fits["teleweld"]) / np.median(fits["on-clock"])
    tracked99 = np.percentile(fits["teleweld"], 99) / np.percentile(fits["on-clock"], 99)
    print(f"  phase tracking's share: median {tracked:.2f}x, p99 {tracked99:.2f}x")
    ratio = np.median(fits["teleweld"]) / np.median(fits["acf-spline"])
    ratio99 = np.percentile(fits["teleweld"], 99) / np.percentile(fits["acf-spline"], 99)
    print(f"  default against the former default: median {ratio:.2f}x, p99 {ratio99:.2f}x")

    residual = fit_linear_direction(poses[:, 1], params.sample_time).residual
    m = params.acf_horizon
    searches = interleaved(
        {
            "sampled": lambda: sampled_acf_period(
                residual,
                horizon=m,
                probe_spacing=params.probe_spacing,
                sample_time=params.sample_time,
            ),
            "direct": lambda: highest_acf_peak(acf_direct(residual, m)),
            "fft": lambda: highest_acf_peak(acf_fft(residual, m)),
        },
        PERIOD_RUNS,
    )
    base = searches["sampled"]
    print(row(f"period of y, sampled ACF (spacing {params.probe_spacing})", base, "ms"))
    print(row("period of y, acf_direct + highest_acf_peak", searches["direct"], "ms", base))
    print(row("period of y, acf_fft + highest_acf_peak", searches["fft"], "ms", base))

    one = batched(model.sample_into, SAMPLE_BATCHES)
    default_model = improved.fit(poses)
    one_default = batched(default_model.sample_into, SAMPLE_BATCHES)
    loop = batched(noop, SAMPLE_BATCHES // 3)
    k = np.arange(1, round(30.0 / params.sample_time) + 1)
    horizons = interleaved({"horizon": lambda: model.horizon(k)}, HORIZON_RUNS)["horizon"]
    print(row("one sample, model.sample_into(k, out)", one, "us"))
    harmonics = default_model.axis("y").period
    label = f"one sample, default (H={getattr(harmonics, 'harmonics', 0)}, C2 blend)"
    print(row(label, one_default, "us", one))
    print(row("  (loop + call of a no-op, included above)", loop, "us"))
    print(row(f"30 s horizon, model.horizon(k), {k.size} samples", horizons, "ms"))

    fit_ms = np.median(fits["sampled"]) / 1e6
    sample_us = np.median(one) / 1e3
    default_us = np.median(one_default) / 1e3
    return (
        f"  {title}: fit median {fit_ms:.3f} ms <= {FIT_TARGET_MS:g} ms "
        f"{verdict(fit_ms, FIT_TARGET_MS)}; one sample median {sample_us:.2f} us <= "
        f"{SAMPLE_TARGET_US:g} us {verdict(sample_us, SAMPLE_TARGET_US)}; default's sample "
        f"{default_us:.2f} us {verdict(default_us, SAMPLE_TARGET_US)}"
    )


def main() -> None:
    began = time.perf_counter()
    print("teleweld extrapolation benchmark")
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"{os.cpu_count()} CPUs, {platform.machine()}"
    )
    print(
        f"window 15 s at 250 Hz, {FIT_RUNS} fits per method, {PERIOD_RUNS} period searches, "
        f"{SAMPLE_BATCHES}x{SAMPLE_BATCH} samples, {HORIZON_RUNS} horizons"
    )
    verdicts: list[str] = []

    variants = [
        ("tremor 0.5 mm, threshold 3.0 mm", 0.5, ExtrapolationParams(), 11),
        ("tremor 2.5 mm, threshold 2.0 mm", 2.5, ExtrapolationParams(tremor_threshold_mm=2.0), 12),
    ]
    for title, tremor, params, seed in variants:
        verdicts.append(bench_variant(title, tremor, params, seed))

    print()
    print("targets (sampled-ACF fit; one 4 ms cycle's sample):")
    print("\n".join(verdicts))
    print(f"total {time.perf_counter() - began:.1f} s")


if __name__ == "__main__":
    main()
