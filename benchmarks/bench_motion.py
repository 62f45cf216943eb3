"""Cost of synthesizing a weld and filming it.

Prints median and p99 over many runs of: a 60 s Christmas-tree weld at 250 Hz with the
default operator (drift, wander, tremor, wobble), the same with the exact operator (the
baseline: pattern geometry only), and 50 Hz camera frames of it. Ratios are against the
baseline measured in the same process.

    .venv/bin/python benchmarks/bench_motion.py
"""

import time

import numpy as np

from teleweld.motion import (
    CameraModel,
    OperatorModel,
    camera_frames,
    standard_pattern,
    synthesize_weld,
)

RUNS = 60
DURATION = 60.0


def measure(fn, runs=RUNS):
    fn()  # warm-up
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return np.median(times), np.percentile(times, 99)


def main():
    pattern = standard_pattern("christmas-tree")
    human, exact, camera = OperatorModel(), OperatorModel.exact(), CameraModel()
    weld = synthesize_weld(pattern, human, DURATION, seed=0)
    cases = {
        "synthesize_weld, exact operator (baseline)": lambda: synthesize_weld(
            pattern, exact, DURATION, seed=0
        ),
        "synthesize_weld, default operator": lambda: synthesize_weld(
            pattern, human, DURATION, seed=0
        ),
        "camera_frames (50 Hz, 1 % drops)": lambda: camera_frames(weld, camera, seed=0),
        "camera_frames (bursty drops)": lambda: camera_frames(
            weld, CameraModel(drop_probability=0.05, burst_length=3.0), seed=0
        ),
    }
    print(f"{DURATION:g} s weld, {len(weld.t)} samples, {RUNS} runs each")
    baseline = None
    for name, fn in cases.items():
        median, p99 = measure(fn)
        baseline = baseline or median
        print(
            f"{name:45s} median {median * 1e3:7.2f} ms  p99 {p99 * 1e3:7.2f} ms  "
            f"ratio {median / baseline:5.2f}  ({DURATION / median:,.0f}x real time)"
        )


if __name__ == "__main__":
    main()
