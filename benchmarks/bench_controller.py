"""Cost of the handover controller's cycle, and of the press cycle with the fit in or out of it.

Run: .venv/bin/python benchmarks/bench_controller.py [--presses 40]

Prints median and p99 of a tracking cycle, and the press cycle when the fit runs inside it
(fit_delay_cycles=0, the paper's way) against the deferred fit (the default: the press cycle
only snapshots the window; the fit runs outside the cycle and the switch comes 40 ms later),
for the paper's method and the default method, measured in the same process.
"""

from __future__ import annotations

import argparse
import gc
import math
import time

import numpy as np

from teleweld.control import ControllerParams, ControlState, Footswitch, HandoverController

T = 0.004


def hand(i: int) -> np.ndarray:
    t = i * T
    pose = np.empty(6)
    pose[0] = 150.0
    pose[1] = 6.0 * math.sin(2 * math.pi * t / 1.3) + 0.2 * math.sin(2 * math.pi * 9.7 * t)
    pose[2] = 2.0 * t + 1.5 * math.cos(4 * math.pi * t / 1.3)
    pose[3:] = (1.0, 15.0, 0.0)
    return pose


def stats(ns: list[int]) -> str:
    us = np.asarray(ns) / 1e3
    p50, p99 = np.median(us), np.percentile(us, 99)
    return f"median {p50:8.1f} µs   p99 {p99:8.1f} µs   max {us.max():8.1f} µs"


def press_costs(method: str, delay: int, presses: int) -> tuple[list[int], list[int], list[int]]:
    press, switch, tracking = [], [], []
    hands = [hand(i) for i in range(4000 + 20)]
    for n in range(presses):
        controller = HandoverController(
            hands[0], ControllerParams(method=method, fit_delay_cycles=delay)
        )
        for i in range(1, 3900):
            c = controller.step(hands[i])
            if n == 0 and i > 100:
                tracking.append(c.compute_ns)
        gc.collect()
        gc.disable()
        c = controller.step(hands[3900], [Footswitch(3900 * T)])
        press.append(c.compute_ns)
        for i in range(3901, 3901 + delay + 2):
            c = controller.step(hands[i])
            if c.state is ControlState.EXTRAPOLATING and any(e.kind == "fit" for e in c.events):
                switch.append(c.compute_ns)
        gc.enable()
        assert controller.state is ControlState.EXTRAPOLATING
    return press, switch, tracking


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--presses", type=int, default=40)
    args = parser.parse_args()
    print(f"{args.presses} presses per row, window 15 s at 250 Hz, cycle budget 4 ms (fit ≤ 2 ms)")
    baseline = None
    for method in ("paper", "teleweld"):
        for delay in (0, 10):
            started = time.perf_counter()
            press, switch, tracking = press_costs(method, delay, args.presses)
            where = "fit in the press cycle" if delay == 0 else "fit deferred (inline worker)"
            print(f"\n{method:9s} {where}")
            if baseline is None:
                baseline = float(np.median(tracking))
                print(f"  tracking cycle   {stats(tracking)}")
            print(
                f"  press cycle      {stats(press)}   ({np.median(press) / baseline:.1f}x tracking)"
            )
            if delay:
                print(f"  switch cycle     {stats(switch)}")
            worst = max(press) / 1e6
            verdict = "PASS" if worst <= 2.0 else "MISS"
            took = time.perf_counter() - started
            print(f"  worst press cycle {worst:.2f} ms: {verdict} (≤ 2 ms); {took:.1f} s")


if __name__ == "__main__":
    main()
