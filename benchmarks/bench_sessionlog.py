"""Session log cost: write cost per record, hand-over cost per 4 ms cycle, size per minute.

1. SessionLogWriter, called directly: median and p99 per record kind (a cycle is command,
   state, filtered hand and two velocities, plus a seam segment once a second), against a
   no-op method with the same arguments measured in the same run.
2. SessionLogSink from a loop paced at 4 ms (a 250 Hz robot cycle): the cost of handing one
   cycle's records over (write_cycle, a frame every 5th cycle), and the cost of a fixed piece
   of numpy work standing in for the cycle's compute, with the writer thread running, against
   the same loop handing over to a no-op sink (logging off), in alternating 0.5 s blocks of
   one run. The service's GIL switch interval (0.2 ms) is set as in the service.
3. Log size per minute of a full session with a noisy hand (frames 50 Hz, cycles 250 Hz,
   diagnostics 1 Hz, events), zstd chunks of the default size.

Usage: python benchmarks/bench_sessionlog.py [--runs 20000] [--seconds 20]
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from teleweld.sessionlog import (
    HealthLevel,
    HealthStatus,
    SessionLogSink,
    SessionLogWriter,
    read_session,
)


def report(name, samples, baseline=None):
    median, p99 = np.percentile(samples, [50, 99])
    line = f"{name:<46} median {median:8.2f} µs   p99 {p99:8.2f} µs"
    if baseline is not None:
        b_median, b_p99 = np.percentile(baseline, [50, 99])
        line += f"   vs baseline +{median - b_median:6.2f} / +{p99 - b_p99:6.2f} µs"
    print(line)


class NoOp:
    """The same methods as a writer or sink, doing nothing (logging off)."""

    def write_cycle(self, t, **kwargs):
        pass

    def write_frame(self, t, pose, **kwargs):
        pass

    def write_event(self, t, **kwargs):
        pass


def session_values(n, seed=0):
    rng = np.random.default_rng(seed)
    t = 0.004 * np.arange(n)
    base = np.column_stack(
        [
            400 + 0.1 * t,
            30 * np.sin(2 * np.pi * 1.1 * t) + 2 * t,
            900 + 8 * np.sin(2 * np.pi * 0.9 * t),
            170 + 5 * np.sin(0.1 * t),
            10 + 3 * np.sin(0.2 * t),
            -30 + 2 * np.sin(0.3 * t),
        ]
    )
    hand = base + rng.normal(0, 0.3, base.shape)  # tremor: what compresses least
    velocity = np.gradient(base, t, axis=0) + rng.normal(0, 5, base.shape)
    return t, base, hand, velocity


def cycle_args(k, t, command, hand, velocity):
    return dict(
        cycle=k,
        state="tracking",
        command=command[k],
        hand=hand[k],
        margin_mm=40.0,
        near_edge=False,
        command_velocity=velocity[k],
        hand_velocity=velocity[k],
    )


def bench_writer(runs, folder):
    t, command, hand, velocity = session_values(runs)
    writer = SessionLogWriter.open(folder / "writer.mcap")
    noop = NoOp()
    clock = time.perf_counter_ns
    results = {}
    for name, target in (("no-op", noop), ("writer", writer)):
        cycle = np.empty(runs)
        frame = np.empty(runs // 5)
        for k in range(runs):
            args = cycle_args(k, t[k], command, hand, velocity)
            start = clock()
            target.write_cycle(float(t[k]), **args)
            cycle[k] = clock() - start
            if k % 5 == 0:
                start = clock()
                target.write_frame(float(t[k]), hand[k], sender_time=float(t[k]), seq=k // 5)
                frame[k // 5] = clock() - start
        results[name] = (cycle / 1e3, frame / 1e3)
    writer.close()
    print("1. SessionLogWriter, direct (µs per call)")
    report("write_cycle (5 messages)", results["writer"][0], results["no-op"][0])
    report("write_frame (2 messages)", results["writer"][1], results["no-op"][1])


def compute_work(buffer):
    # a fixed piece of numpy work, about the size of a filter + controller step
    for _ in range(20):
        np.dot(buffer, buffer)
        np.sin(buffer, out=buffer)


def paced_loop(targets, seconds, t, command, hand, velocity, block_s=0.5):
    """A 4 ms-paced loop that hands each cycle to the targets in turn, one block each.

    Alternating blocks (rather than one run after the other) expose both to the same load
    of this shared machine.
    """
    clock = time.perf_counter_ns
    n = int(seconds / 0.004)
    block = max(1, int(block_s / 0.004))
    handover = {name: [] for name in targets}
    compute = {name: [] for name in targets}
    names = list(targets)
    buffer = np.linspace(0, 1, 64)
    next_tick = time.perf_counter()
    for k in range(n):
        name = names[(k // block) % len(names)]
        target = targets[name]
        next_tick += 0.004
        start = clock()
        compute_work(buffer)
        compute[name].append(clock() - start)
        args = cycle_args(k, t[k], command, hand, velocity)
        start = clock()
        target.write_cycle(float(t[k]), **args)
        if k % 5 == 0:
            target.write_frame(float(t[k]), hand[k], sender_time=float(t[k]), seq=k // 5)
        handover[name].append(clock() - start)
        pause = next_tick - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
    return (
        {name: np.array(v) / 1e3 for name, v in handover.items()},
        {name: np.array(v) / 1e3 for name, v in compute.items()},
    )


def bench_sink(seconds, folder):
    n = int(seconds / 0.004) + 1
    t, command, hand, velocity = session_values(n, seed=1)
    previous = sys.getswitchinterval()
    sys.setswitchinterval(0.0002)
    try:
        sink = SessionLogSink.open(folder / "sink.mcap")
        handover, compute = paced_loop(
            {"on": sink, "off": NoOp()}, seconds, t, command, hand, velocity
        )
        sink.close()
    finally:
        sys.setswitchinterval(previous)
    print(
        f"2. SessionLogSink from a loop paced at 4 ms ({seconds:g} s, logging on and off in "
        "alternating 0.5 s blocks; µs per cycle)"
    )
    report("hand-over of one cycle (+ frame every 5th)", handover["on"], handover["off"])
    report("compute work in the cycle, logging on", compute["on"], compute["off"])
    report("compute work in the cycle, logging off", compute["off"])
    print(
        f"   sink: dropped {sink.dropped}, high water {sink.high_water} records, "
        f"failed {sink.failed}"
    )


def bench_size(folder):
    minutes = 1.0
    n = int(minutes * 60 / 0.004)
    t, command, hand, velocity = session_values(n, seed=2)
    path = folder / "size.mcap"
    writer = SessionLogWriter.open(path)
    start = time.perf_counter()
    for k in range(n):
        if k % 5 == 0:
            writer.write_frame(float(t[k]), hand[k], sender_time=float(t[k]), seq=k // 5)
        writer.write_cycle(float(t[k]), **cycle_args(k, t[k], command, hand, velocity))
        if k % 250 == 0:
            writer.write_diagnostics(
                float(t[k]),
                [
                    HealthStatus(
                        "teleweld: robot link",
                        HealthLevel.OK,
                        "locked",
                        {"packets": str(k), "late": "0", "malformed": "0"},
                    ),
                    HealthStatus(
                        "teleweld: filter",
                        HealthLevel.OK,
                        "tracking",
                        {"frames": str(k // 5), "outliers": "0"},
                    ),
                ],
            )
        if k % 2500 == 0:
            writer.write_event(float(t[k]), kind="state", message="now tracking")
    writer.close()
    elapsed = time.perf_counter() - start
    size = path.stat().st_size
    start = time.perf_counter()
    log = read_session(path)
    read_s = time.perf_counter() - start
    messages = sum(log.counts.values())
    print("3. Log size of a full session (noisy hand, 250 Hz cycles, 50 Hz frames)")
    print(
        f"   {size / 1e6 / minutes:.2f} MB per minute ({messages} messages, "
        f"{size / messages:.1f} B each); written in {elapsed:.2f} s "
        f"({elapsed / minutes / 60 * 100:.1f} % of one core), read back in {read_s:.2f} s"
    )


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20000)
    parser.add_argument("--seconds", type=float, default=20.0)
    options = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bench_writer(options.runs, folder)
        bench_sink(options.seconds, folder)
        bench_size(folder)


if __name__ == "__main__":
    main()
