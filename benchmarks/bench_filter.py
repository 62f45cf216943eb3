"""Input filter: per-call cost and quality against the two baselines, in one run.

Cost: ``step`` and ``push_frame`` timed call by call (perf_counter_ns) over a 50 Hz frame /
250 Hz cycle loop, median and p99, and the ratio to HoldLastFrame measured in the same run.

Quality: a seeded 60 s weave-like signal -- y: 4 mm/s travel + 1.0 mm at 0.8 Hz; z: 4.0 mm at
0.8 Hz + 1.5 mm at 1.6 Hz; x and the angles slow drifts -- seen by a 50 Hz camera with
Gaussian timing jitter (sd 2 ms, clipped at 6 ms), 2 % of the frames dropped and 0.05 mm /
0.05 deg noise. Lag (y and z pooled, cross-correlation against the truth at 250 Hz), RMS of
the y-z distance to the truth, peak jerk of y and z (larger of the two).

Run: .venv/bin/python benchmarks/bench_filter.py [--calls N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from teleweld.filtering import (
    FilterOutput,
    FilterParams,
    HoldLastFrame,
    LinearInterpolationLate,
    PoseFilter,
    lag_by_cross_correlation,
    peak_jerk,
    run_filter,
)

FILTERS = {
    "kalman+PT-2": PoseFilter,
    "hold last frame": HoldLastFrame,
    "lin. interp. late": LinearInterpolationLate,
}


def truth(t: np.ndarray) -> np.ndarray:
    w = 2 * np.pi * 0.8
    p = np.zeros((t.size, 6))
    p[:, 0] = 100.0 + 0.5 * np.sin(2 * np.pi * 0.3 * t)
    p[:, 1] = 4.0 * t + 1.0 * np.sin(w * t)
    p[:, 2] = 4.0 * np.sin(w * t) + 1.5 * np.sin(2 * w * t + 0.7)
    p[:, 3] = 2.0 * np.sin(2 * np.pi * 0.5 * t)
    p[:, 4] = 1.0 * np.sin(2 * np.pi * 0.4 * t + 1.0)
    p[:, 5] = 90.0 + 0.5 * t
    return p


def camera(duration: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    k = np.arange(round(duration / 0.02))
    t = 0.1 + 0.02 * k + np.clip(rng.normal(0.0, 0.002, k.size), -0.006, 0.006)
    t = t[rng.random(k.size) >= 0.02]
    return t, truth(t) + rng.normal(0.0, 0.05, (t.size, 6))


def timing(calls: int) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    ft, fp = camera(calls * 0.02 + 1.0, seed=2)
    ct = 0.1 + 0.004 * np.arange(1, calls * 5 + 1)
    result = {}
    for name, cls in FILTERS.items():
        f = cls(FilterParams())
        out = FilterOutput()
        push_ns, step_ns = [], []
        k = 0
        clock = time.perf_counter_ns
        for t in ct:
            while k < ft.size and ft[k] <= t:
                t0 = clock()
                f.push_frame(ft[k], fp[k])
                push_ns.append(clock() - t0)
                k += 1
            t0 = clock()
            f.step(t, out)
            step_ns.append(clock() - t0)
        result[name] = (np.array(step_ns) / 1e3, np.array(push_ns) / 1e3)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=12000, help="frames pushed (steps: 5x)")
    args = parser.parse_args()

    cost = timing(args.calls)
    base_step = np.median(cost["hold last frame"][0])
    base_push = np.median(cost["hold last frame"][1])
    print(f"cost per call, us ({args.calls} push_frame, {5 * args.calls} step calls)")
    print(
        f"{'filter':<19}{'step med':>9}{'p99':>8}{'x hold':>8}"
        f"{'push med':>10}{'p99':>8}{'x hold':>8}"
    )
    for name, (s, p) in cost.items():
        print(
            f"{name:<19}{np.median(s):9.2f}{np.percentile(s, 99):8.2f}"
            f"{np.median(s) / base_step:8.2f}{np.median(p):10.2f}{np.percentile(p, 99):8.2f}"
            f"{np.median(p) / base_push:8.2f}"
        )

    duration = 60.0
    ft, fp = camera(duration, seed=20210077)
    ct = 0.1 + 0.004 * np.arange(1, round(duration / 0.004))
    ref = truth(ct)
    keep = ct > 1.1  # after the start-up
    print(
        f"\nquality on a {duration:.0f} s weave (0.8 + 1.6 Hz + 4 mm/s ramp), 50 Hz camera, "
        f"2 ms jitter, {100 * (1 - ft.size / round(duration / 0.02)):.1f} % dropped, 0.05 mm noise"
    )
    print(f"{'filter':<19}{'lag ms':>8}{'RMS y-z mm':>12}{'max err mm':>12}{'peak jerk mm/s3':>17}")
    for name, cls in FILTERS.items():
        run = run_filter(cls(FilterParams()), ft, fp, ct)
        y, r = run.position[keep, 1:3], ref[keep, 1:3]
        lag = lag_by_cross_correlation(r, y, 0.004, 0.1)
        dist = np.linalg.norm(y - r, axis=1)
        jerk = float(np.max(peak_jerk(y, 0.004)))
        print(
            f"{name:<19}{1e3 * lag:8.2f}{np.sqrt(np.mean(dist**2)):12.3f}{dist.max():12.3f}"
            f"{jerk:17.3g}"
        )


if __name__ == "__main__":
    main()
