"""RSI cycle cost and a loopback run of the robot simulator against the reference peer.

1. Parse one <Rob> packet and build one <Sen> reply (limiter + template), median and p99 over
   many runs, against a naive ElementTree baseline (ET.fromstring without the safety checks,
   reply built with ET.SubElement and ET.tostring) measured in the same process.
2. The correction limiter's ``limit()`` without and with its ramp (serve's defaults: 1 mm
   and 0.32 mm per cycle², i.e. 250 mm/s and 20 m/s² at 4 ms), interleaved in the same
   process, on a weave it follows and on a catch-up; then what the ramp does: cycles to
   rejoin a 10 mm command from rest against the closed-form bang-coast-bang optimum, and
   the peak speed and change of speed the robot applies after 40 lost replies in a weave,
   without the ramp, with it (serve's) and with ``restart_from_rest`` (offline: a robot model
   that holds while its replies are lost).
3. RobotSimulator (this process) <-> RsiReferencePeer (a child process) over loopback UDP on
   the 4 ms clock: late replies and reply latency p50/p99/max.

With ``--against SRC`` (another checkout's ``src``, e.g. ``git worktree add /tmp/base
a36bf21`` then ``/tmp/base/src``) the parse is also timed with that checkout's
``teleweld/robot/_rsi.py``, interleaved with this tree's in the same process (the safety
checks -- size, ``<!``, UTF-8 -- are the same in both), and the ratio is printed.

Usage: python benchmarks/bench_rsi.py [--runs 20000] [--seconds 20] [--against SRC]
"""

import argparse
import importlib.util
import logging
import math
import multiprocessing as mp
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from teleweld.control import MotionLimiter, MotionLimits
from teleweld.robot import (
    CorrectionLimiter,
    CorrectionLimits,
    CorrectionRamp,
    RobotSimulator,
    RsiReferencePeer,
    RsiResponder,
    default_rsi_config,
    parse_robot_packet,
)


def timed(function, runs):
    samples = np.empty(runs, dtype=np.int64)
    clock = time.perf_counter_ns
    for i in range(runs):
        start = clock()
        function(i)
        samples[i] = clock() - start
    return samples / 1e3  # µs


def naive_cycle(data, config, command):
    root = ET.fromstring(data)
    ipoc = root.find("IPOC").text
    sen = ET.Element("Sen", Type=config.sentype)
    ET.SubElement(sen, "EStr").text = ""
    ET.SubElement(sen, "RKorr", {a: f"{v:.4f}" for a, v in zip("XYZABC", command, strict=True)})
    ET.SubElement(sen, "DiO").text = "0"
    ET.SubElement(sen, "Tech", T21="0.0000")
    ET.SubElement(sen, "IPOC").text = ipoc
    return ET.tostring(sen)


def report(name, samples, baseline=None):
    median, p99 = np.percentile(samples, [50, 99])
    line = f"{name:<44} median {median:7.2f} µs   p99 {p99:7.2f} µs"
    if baseline is not None:
        line += f"   ratio vs baseline (median) {np.median(baseline) / median:5.2f}x"
    print(line)


def bench_cycle(runs):
    config = default_rsi_config()
    sim = RobotSimulator(config, port=49152)
    packets = [
        sim.rob_packet(4 * i, (445.0 + 0.001 * i, 0, 890, 180, 0, 180), 0) for i in range(64)
    ]
    commands = [tuple(math.sin(0.01 * i + k) for k in range(6)) for i in range(64)]
    responder = RsiResponder(config, limits=CorrectionLimits(total=5.0, step=1.0))

    def ours(i):
        packet = parse_robot_packet(packets[i & 63])
        responder.respond(packet, commands[i & 63])

    def baseline(i):
        naive_cycle(packets[i & 63], config, commands[i & 63])

    def parse_only(i):
        parse_robot_packet(packets[i & 63])

    parsed = [parse_robot_packet(p) for p in packets]

    def build_only(i):
        responder.builder.build(parsed[i & 63].ipoc_text, commands[i & 63])

    def naive_build(i):
        sen = ET.Element("Sen", Type="Teleweld")
        ET.SubElement(sen, "EStr").text = ""
        attrs = {a: f"{v:.4f}" for a, v in zip("XYZABC", commands[i & 63], strict=True)}
        ET.SubElement(sen, "RKorr", attrs)
        ET.SubElement(sen, "DiO").text = "0"
        ET.SubElement(sen, "Tech", T21="0.0000")
        ET.SubElement(sen, "IPOC").text = parsed[i & 63].ipoc_text
        ET.tostring(sen)

    for function in (ours, baseline, parse_only, build_only, naive_build):
        timed(function, 2000)  # warm up
    base = timed(baseline, runs)
    mine = timed(ours, runs)
    print(
        f"packet {len(packets[0])} bytes, "
        f"reply {len(responder.respond(parsed[0], commands[0]))} bytes, {runs} runs each"
    )
    report("baseline: naive ElementTree parse + build", base)
    report("teleweld: safe parse + limit + template reply", mine, base)
    naive_b = timed(naive_build, runs)
    report("baseline: ElementTree reply build only", naive_b)
    report("teleweld: template reply build only", timed(build_only, runs), naive_b)
    report("teleweld: safe parse only", timed(parse_only, runs))


def bench_parse_against(src, runs):
    """This tree's parse against another checkout's, in rounds, in the same process."""
    path = Path(src) / "teleweld" / "robot" / "_rsi.py"
    spec = importlib.util.spec_from_file_location("teleweld.robot._rsi_before", path)
    before = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = before  # dataclasses look their module up there
    spec.loader.exec_module(before)
    sim = RobotSimulator(default_rsi_config(), port=49152)
    packets = [
        sim.rob_packet(4 * i, (445.0 + 0.001 * i, 0, 890, 180, 0, 180), 0) for i in range(64)
    ]
    for packet in packets:  # the same values from both
        old, new = before.parse_robot_packet(packet), parse_robot_packet(packet)
        assert (old.ipoc, old.rist, old.aipos, old.delay) == (
            new.ipoc,
            new.rist,
            new.aipos,
            new.delay,
        )
        assert dict(old.values) == dict(new.values)
    samples = {"before": [], "after": []}
    functions = {"before": before.parse_robot_packet, "after": parse_robot_packet}
    for _ in range(5):  # interleaved rounds: load drifts hit both alike
        for name, parse in functions.items():
            timed(lambda i, parse=parse: parse(packets[i & 63]), 2000)
            samples[name].append(timed(lambda i, parse=parse: parse(packets[i & 63]), runs // 5))
    old, new = np.concatenate(samples["before"]), np.concatenate(samples["after"])
    print(f"parse, {src} against this tree, {len(old)} runs each, interleaved:")
    report("before: safe parse", old)
    report("after: safe parse", new, old)
    p99 = np.percentile(old, 99) / np.percentile(new, 99)
    print(f"{'':<44} ratio vs before (p99) {p99:5.2f}x")


SERVE_RAMP = CorrectionRamp.per_second(250.0, 20000.0, 90.0, 5000.0, cycle_time=0.004)
SERVE_LIMITS = CorrectionLimits(total=[300.0] * 3 + [15.0] * 3, step=[1.0] * 3 + [0.5] * 3)


def _weave(cycles, amplitude=20.0, period=1.5, dt=0.004):
    """A weave through the cell's own MotionLimiter (serve's [limits]): a legitimate command."""
    motion = MotionLimiter(MotionLimits(), dt)
    start = np.array([445.0, 0.0, 700.0, 0.0, 90.0, 0.0])
    motion.reset(start)
    out = []
    for k in range(cycles):
        t = k * dt
        target = start.copy()
        target[1] += amplitude * math.sin(2 * math.pi * t / period)
        target[2] += 0.3 * amplitude * math.sin(4 * math.pi * t / period)
        out.append(tuple(motion.step(target)[0] - start))
    return out


def bench_limit(runs):
    """limit() without and with the ramp, interleaved rounds, on tracking and on catch-up."""
    weave = _weave(4096)
    jumps = [(10.0 * (k // 50 % 2), 0.0, 0.0, 0.0, 0.0, 0.0) for k in range(4096)]
    print(f"CorrectionLimiter.limit(), {runs} calls each, interleaved in 5 rounds:")
    for name, stream in (("weave it follows", weave), ("10 mm jumps (catch-up)", jumps)):
        samples = {"no ramp": [], "ramp": []}
        limiters = {
            "no ramp": CorrectionLimiter(SERVE_LIMITS),
            "ramp": CorrectionLimiter(SERVE_LIMITS, SERVE_RAMP),
        }
        for _ in range(5):
            for key, limiter in limiters.items():
                timed(lambda i, f=limiter.limit, c=stream: f(c[i & 4095]), 1000)
                samples[key].append(
                    timed(lambda i, f=limiter.limit, c=stream: f(c[i & 4095]), runs // 5)
                )
        base, ramp = np.concatenate(samples["no ramp"]), np.concatenate(samples["ramp"])
        report(f"  {name}: without ramp", base)
        line = f"  {name}: with ramp"
        median, p99 = np.percentile(ramp, [50, 99])
        print(
            f"{line:<44} median {median:7.2f} µs   p99 {p99:7.2f} µs   cost vs without "
            f"(median) {median / np.median(base):5.2f}x, (p99) "
            f"{p99 / np.percentile(base, 99):5.2f}x"
        )


def _rejoin_cycles(limiter, command, cycles=200):
    goal = np.round(np.array(command) * 10**limiter.precision)
    within = [
        np.abs(np.array(limiter.limit(command).steps) - goal).max() <= 1 for _ in range(cycles)
    ]
    last_out = max((i for i, w in enumerate(within) if not w), default=-1)
    return last_out + 2


def _applied_after_loss(ramp, cycles=1000, lost=(400, 40)):
    """A robot that applies each reply except a run of lost ones (it holds through them),
    the link calling keep_unconfirmed on every cycle after a lost reply."""
    limiter = CorrectionLimiter(SERVE_LIMITS, ramp)
    weave = _weave(cycles)
    robot, positions, applied, behind = np.zeros(3), [], [], []
    for k, command in enumerate(weave):
        if lost[0] < k <= lost[0] + lost[1]:
            limiter.keep_unconfirmed()  # the robot's Delay rose: the last reply was lost
        out = limiter.limit(command)
        is_lost = lost[0] <= k < lost[0] + lost[1]
        if not is_lost:
            robot = np.array(out.offset[:3])
        positions.append(robot)
        applied.append(not is_lost)
        behind.append(np.linalg.norm(np.array(out.offset[:3]) - np.array(command[:3])))
    p, a = np.array(positions), np.array(applied)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    change = np.linalg.norm(np.diff(p, 2, axis=0), axis=1)
    pairs, triples = a[:-1] & a[1:], a[:-2] & a[1:-1] & a[2:]
    end = lost[0] + lost[1]
    rejoin = next(k for k in range(end, cycles) if behind[k] < 1e-4) - end
    return (
        steps[pairs].max() / 0.004,
        change[triples].max() / 0.004**2 / 1000.0,
        steps.max() / 0.004,
        change.max() / 0.004**2 / 1000.0,
        max(behind),
        rejoin,
    )


def bench_catch_up():
    ramp = SERVE_RAMP
    limiter = CorrectionLimiter(SERVE_LIMITS, ramp)
    got = _rejoin_cycles(limiter, (10.0, 0, 0, 0, 0, 0))
    speed, change = ramp.speed, ramp.change
    optimum = 10.0 / speed + speed / change if 10.0 >= speed**2 / change else 0.0
    plain = _rejoin_cycles(CorrectionLimiter(SERVE_LIMITS), (10.0, 0, 0, 0, 0, 0))
    diagonal = _rejoin_cycles(
        CorrectionLimiter(SERVE_LIMITS, ramp), (10 / 3**0.5, 10 / 3**0.5, 10 / 3**0.5, 0, 0, 0)
    )
    print(
        f"10 mm from rest at {speed:g} mm/cycle, {change:g} mm/cycle²: rejoined (within 1 grid "
        f"unit) after {got} cycles along X, {diagonal} along the diagonal; bang-coast-bang "
        f"optimum {optimum:.3f} cycles; without the ramp {plain} cycles (at 250 mm/s per axis "
        "from a standstill)"
    )
    print("40 lost replies in a 20 mm / 1.5 s weave (MotionLimiter command), robot applies:")
    restart = CorrectionRamp.per_second(
        250.0, 20000.0, 90.0, 5000.0, cycle_time=0.004, restart_from_rest=True
    )
    for name, r in (("without ramp", None), ("with ramp", ramp), ("+ restart", restart)):
        v, a, v_all, a_all, behind, rejoin = _applied_after_loss(r)
        print(
            f"  {name:<13} replies in time: peak {v:6.1f} mm/s, {a:6.1f} m/s²;  every cycle "
            f"(the robot's stop at the loss and its restart included): {v_all:6.1f} mm/s, "
            f"{a_all:6.1f} m/s²;  backlog {behind:.2f} mm, rejoined {rejoin} cycles after"
        )
    print("  limits: 250 mm/s, 20 m/s² ([limits] max_speed_mm_s, max_acceleration_mm_s2)")


def _peer_main(port_queue, stop_event):
    def command(packet):
        k = packet.ipoc / 4
        return (2.0 * math.sin(0.01 * k), 1.5 * math.cos(0.013 * k), 0.0, 0.0, 0.0, 0.2)

    peer = RsiReferencePeer(command)
    port_queue.put(peer.address[1])
    peer.start(idle_timeout=5.0)
    stop_event.wait()
    peer.close()
    port_queue.put((len(peer.packets), dict(peer.refused)))


def bench_loopback(seconds):
    context = mp.get_context("spawn")
    queue, stop = context.Queue(), context.Event()
    process = context.Process(target=_peer_main, args=(queue, stop), daemon=True)
    process.start()
    port = queue.get(timeout=30)
    time.sleep(0.2)
    result = RobotSimulator(port=port, duration=seconds).run()
    stop.set()
    answered, refused = queue.get(timeout=30)
    process.join(10)
    lat = result.latencies_ns / 1e3
    p50, p99 = np.percentile(lat, [50, 99])
    print(
        f"loopback {seconds:g} s at 4 ms: {result.cycles} packets sent, peer saw {answered} "
        f"(refused {refused or 0}), on time {result.on_time}, late {result.late}, "
        f"stale {result.stale}, malformed {result.malformed}, own overruns {result.overruns}"
    )
    print(f"reply latency: p50 {p50:.0f} µs, p99 {p99:.0f} µs, max {lat.max():.0f} µs")
    print(f"stop: {result.stop_reason} ({result.message})")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20000)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--against", help="another checkout's src: its parse, timed beside")
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    bench_cycle(args.runs)
    bench_limit(args.runs)
    bench_catch_up()
    if args.against:
        bench_parse_against(args.against, args.runs)
    bench_loopback(args.seconds)


if __name__ == "__main__":
    main()
