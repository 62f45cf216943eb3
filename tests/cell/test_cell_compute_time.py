"""A cycle's ``compute_ns`` leaves out a fit run inline, as the controller's own does.

Offline sessions fit inline (``fit_worker="inline"``) for reproducibility; the fit's time is
reported as its ``fit_ms``, and ``ControllerParams`` documents that it is left out of the
cycle's compute time. The cell's own ``compute_ns`` measured around the whole update and
counted it: ``teleweld session`` printed "controller step: … max 478385.8 µs". Truth by
construction: a clock that moves only when read (1 µs a reading) and by 5 s inside the fit.
"""

from __future__ import annotations

import math
import time

from teleweld.cell import CellCycle, CellSettings, CycleInput, CycleOutput
from teleweld.control import ControllerParams
from teleweld.extrapolation import ExtrapolationParams

DT = 0.004
FIT_NS = 5_000_000_000
START = (445.0, 0.0, 892.0, 180.0, 0.0, 180.0)


class _Clock:
    def __init__(self) -> None:
        self.ns = 0

    def __call__(self) -> int:
        self.ns += 1_000
        return self.ns


class _SlowFit:
    """The controller's method, with 5 s of the fake clock spent in every fit."""

    def __init__(self, method, clock: _Clock) -> None:
        self._method, self._clock = method, clock

    def fit(self, window):
        self._clock.ns += FIT_NS
        return self._method.fit(window)

    def __getattr__(self, name):
        return getattr(self._method, name)


def test_an_inline_fit_is_not_the_cycles_compute_time(monkeypatch):
    clock = _Clock()
    monkeypatch.setattr(time, "perf_counter_ns", clock)
    params = ControllerParams(
        extrapolation=ExtrapolationParams(fit_window_s=2.0), method="paper", fit_worker="inline"
    )
    cycle = CellCycle(CellSettings(controller=params))
    cycle.controller.method = _SlowFit(cycle.controller.method, clock)
    cycle_input, out = CycleInput(), CycleOutput()
    computes, press_cycle, fits = [], 650, []
    try:
        for k in range(1, 800):
            t = k * DT
            if k % 5 == 0:  # a 2 Hz weave travelling in y
                y = 6.0 * math.sin(2 * math.pi * t / 0.5) + 4.0 * t
                cycle_input.add_frame(t, t, (150.0, y, 0.0, 0.0, 15.0, 0.0))
            if k == press_cycle:
                cycle_input.add_press("pedal", t)
            cycle_input.t, cycle_input.robot_pose = t, START
            cycle.update(cycle_input, out)
            computes.append(out.compute_ns)
            fits += [e for e in out.events if e.kind.value == "fit"]
    finally:
        cycle.close()
    assert out.state.value == "extrapolating" and len(fits) == 1  # the fit ran, inline
    assert max(computes) < FIT_NS / 10  # no cycle carries the fit's 5 s
