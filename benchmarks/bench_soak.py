"""Loopback soak of the whole cell at 4 ms: service + robot simulator + pose simulator.

Three processes (multiprocessing, spawn): ``teleweld serve`` (defaults, except correction
and workspace limits wide enough for a long seam), the KUKA controller stand-in
(teleweld.robot.RobotSimulator, the clock) and the streaming synthetic welder (50 Hz,
Christmas tree, a handover to the extrapolation and back every 30 s, so the soak includes
fits). A telemetry receiver in this process drains the GUI datagrams.

Reported: late replies (target 0) and the reply latency p50/p99/max from the robot's side,
the service's per-cycle compute and reply latency from its own side, and the telemetry cost.
Baseline, measured in the same run: the same robot simulator against the minimal RSI peer
(teleweld.robot.RsiReferencePeer, no filter, no controller, no telemetry) in its own
process; the ratio says what the service costs over answering at all.

    python benchmarks/bench_soak.py --minutes 10
    python benchmarks/bench_soak.py --minutes 2 --hog     # with a CPU hog on the other core
    python benchmarks/bench_soak.py --minutes 2 --log-compare   # session log off, then on

``--log-compare`` runs the soak in one run with the session log (MCAP) off and on, in
``--repeats`` interleaved pairs (off, on, off, on: the spread between pairs is the noise),
and prints late replies, compute and reply p99 of both, the hand-over cost after the reply,
the log's size per minute and what writing it costs (re-encoding the log's own records
through ``SessionLogWriter``, CPU seconds per minute of session).

    python benchmarks/bench_soak.py --minutes 1 --against /tmp/base/src   # before/after

``--against SRC`` first runs the same soak with ``PYTHONPATH=SRC`` (another checkout's
``src``, e.g. a ``git worktree`` of an earlier commit) in a child process, then this
tree's, and prints the service's per-cycle compute and reply latency of both side by side
with their ratio (the same machine, the same session, one after the other).
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from teleweld.robot import CorrectionLimits, RobotSimulator, RsiReferencePeer
from teleweld.service import parse_config, run_cell


def _peer_main(queue, duration):
    limits = CorrectionLimits(total=100.0, step=100.0)
    with RsiReferencePeer(limits=limits) as peer:
        queue.put(peer.address[1])
        peer.serve(idle_timeout=2.0 + duration)


def baseline(duration_s: float) -> np.ndarray:
    ctx = multiprocessing.get_context("spawn")
    queue = ctx.Queue()
    process = ctx.Process(target=_peer_main, args=(queue, duration_s), daemon=True)
    process.start()
    port = queue.get(timeout=60)
    result = RobotSimulator(port=port, duration=duration_s).run()
    process.terminate()
    process.join(5)
    return result


def stats(ns: np.ndarray) -> str:
    if ns.size == 0:
        return "no samples"
    p50, p99 = np.percentile(ns, [50, 99]) / 1e3
    return f"p50 {p50:7.0f} us  p99 {p99:7.0f} us  max {ns.max() / 1e3:7.0f} us"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="soak length (default 10)")
    parser.add_argument("--hog", action="store_true", help="run a CPU hog process meanwhile")
    parser.add_argument("--baseline-s", type=float, default=30.0, help="baseline length (s)")
    parser.add_argument("--json", help="write the figures to this file")
    parser.add_argument(
        "--realtime", type=int, default=0, help="SCHED_FIFO priority of the service (0: none)"
    )
    parser.add_argument(
        "--log-compare",
        action="store_true",
        help="soak with the session log off, then on (each --minutes), and compare",
    )
    parser.add_argument(
        "--repeats", type=int, default=2, help="with --log-compare: off/on pairs (default 2)"
    )
    parser.add_argument("--against", help="also run another checkout's src first (before)")
    args = parser.parse_args()
    if args.log_compare:
        log_compare(args.minutes, args.json, args.repeats)
        return
    if args.against:
        compare(args)
        return
    duration = args.minutes * 60.0
    logging.basicConfig(level=logging.ERROR)

    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(0.2)
    received = [0]
    stop = threading.Event()

    def drain():
        while not stop.is_set():
            try:
                receiver.recv(4096)
                received[0] += 1
            except TimeoutError:
                pass

    thread = threading.Thread(target=drain, daemon=True)
    thread.start()

    config = parse_config(
        {
            "link": {
                "rsi_port": 0,
                "pose_port": 0,
                "footswitch_port": 0,
                "telemetry_port": receiver.getsockname()[1],
            },
            "rsi": {"correction_total": [3000.0] * 3 + [15.0] * 3},
            # a long seam: the stand-in robot's own correction limit is as wide
            "robot": {"correction_limit_mm": 3000.0},
            "limits": {"workspace_min": [-5000.0] * 3, "workspace_max": [5000.0] * 3},
            "process": {"realtime_priority": args.realtime},
        },
        source="bench_soak",
    )
    presses = []
    t = 20.0
    while t + 15.0 < duration:
        presses += [t, t + 12.0]
        t += 30.0

    hog = None
    if args.hog:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        print(
            f"soak: {args.minutes:g} min at 4 ms, {len(presses)} presses"
            + (", CPU hog running" if hog else ""),
            flush=True,
        )
        started = time.monotonic()
        result = run_cell(
            config,
            duration,
            presses=tuple(presses),
            log_level=logging.ERROR,
            # count every late reply instead of stopping at the robot's 100
            robot_options={"max_late": 10**9},
        )
        wall = time.monotonic() - started
        print(f"baseline: {args.baseline_s:g} s against RsiReferencePeer", flush=True)
        base = baseline(args.baseline_s)
    finally:
        if hog is not None:
            hog.kill()
            hog.wait()
        stop.set()
        thread.join(2)

    robot, service = result.robot, result.service
    fits = [e for e in service.events if e["kind"] == "fit"]
    refusals = [e for e in service.events if e["kind"] == "refused"]
    print(f"cell ran {wall:.0f} s wall; robot: {robot.message}")
    print(
        f"late replies (robot's count): {robot.late}   [target 0]; stale {robot.stale}, "
        f"malformed {robot.malformed}, capped {robot.capped}, own overruns {robot.overruns}"
    )
    print(f"reply latency, robot side:      {stats(robot.latencies_ns)}  (n={robot.on_time})")
    print(f"  baseline RsiReferencePeer:    {stats(base.latencies_ns)}  (late {base.late})")
    r50 = np.percentile(robot.latencies_ns, 50) / np.percentile(base.latencies_ns, 50)
    r99 = np.percentile(robot.latencies_ns, 99) / np.percentile(base.latencies_ns, 99)
    print(f"  ratio service/baseline:       p50 {r50:.2f}x  p99 {r99:.2f}x")
    s = service
    print(
        f"service reply latency (own):    p50 {s.reply_latency.p50_us:7.0f} us  p99 "
        f"{s.reply_latency.p99_us:7.0f} us  max {s.reply_latency.max_us:7.0f} us"
    )
    print(
        f"service per-cycle compute:      p50 {s.compute.p50_us:7.0f} us  p99 "
        f"{s.compute.p99_us:7.0f} us  max {s.compute.max_us:7.0f} us"
    )
    print(
        f"telemetry cost (after reply):   p50 {s.telemetry_cost.p50_us:7.0f} us  p99 "
        f"{s.telemetry_cost.p99_us:7.0f} us  max {s.telemetry_cost.max_us:7.0f} us; sent "
        f"{s.telemetry['sent']}, dropped {s.telemetry['dropped']}, received {received[0]}"
    )
    print(
        f"service: packets {s.packets}, late {s.late} (own {s.own_late}, superseded "
        f"{s.superseded}), malformed {s.malformed}, watchdog alarms {s.watchdog_alarms}, "
        f"fits {len(fits)}, refusals {len(refusals)}, footswitch presses "
        f"{s.footswitch['presses']}; pose frames used {s.pose['accepted']}"
    )
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(
                {
                    "minutes": args.minutes,
                    "hog": args.hog,
                    "late": robot.late,
                    "latency_us": [
                        *(np.percentile(robot.latencies_ns, [50, 99]) / 1e3).tolist(),
                        robot.latencies_ns.max() / 1e3,
                    ],
                    "service": s.to_dict(),
                },
                handle,
                indent=2,
                default=str,
            )


def _soak_with_log(minutes: float, log_path: str) -> tuple:
    """One soak (defaults, the robot low enough for a long seam); the log on if a path."""
    from teleweld.robot import DEFAULT_START_POSE

    duration = minutes * 60.0
    config = parse_config(
        {
            "link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0, "telemetry": False},
            "limits": {"workspace_min": [-1000.0, -1000.0, -1000.0], "workspace_max": [1000.0] * 3},
            "log": {"path": log_path},
        },
        source="bench_soak --log-compare",
    )
    presses, t = [], 20.0
    while t + 15.0 < duration:
        presses += [t, t + 12.0]
        t += 30.0
    start = (*DEFAULT_START_POSE[:2], 400.0, *DEFAULT_START_POSE[3:])
    result = run_cell(
        config,
        duration,
        presses=tuple(presses),
        log_level=logging.ERROR,
        robot_options={"max_late": 10**9, "start_pose": start},
    )
    return result.robot, result.service


def _write_cost(path: str) -> tuple[float, float]:
    """CPU seconds to encode and write the log's own cycles and frames again, and its span."""
    import os
    import tempfile

    from teleweld.sessionlog import SessionLogWriter, read_session

    log = read_session(path)
    c, f = log.cycles, log.frames
    handle, scratch = tempfile.mkstemp(suffix=".mcap")
    os.close(handle)
    started = time.process_time()
    with SessionLogWriter.open(scratch) as writer:
        j = 0
        for i in range(c.t.size):
            while j < f.t.size and f.cycle[j] <= c.cycle[i]:
                writer.write_frame(f.t[j], f.poses[j], sender_time=f.sender_time[j], seq=j)
                j += 1
            hand = c.hand[i] if np.all(np.isfinite(c.hand[i])) else None
            writer.write_cycle(
                c.t[i],
                cycle=int(c.cycle[i]),
                state=str(c.state[i]),
                command=c.command[i],
                hand=hand,
                margin_mm=c.margin_mm[i],
                command_velocity=c.command_velocity[i],
                hand_velocity=None if hand is None else c.hand_velocity[i],
                compute_us=c.compute_us[i],
                input_t=c.input_t[i],
            )
    cpu = time.process_time() - started
    os.unlink(scratch)
    return cpu, float(c.t[-1] - c.t[0]) if c.t.size > 1 else 0.0


def log_compare(minutes: float, json_path: str | None, repeats: int = 2) -> None:
    """The soak with the session log off and on, in one run (see the module docstring)."""
    import os
    import tempfile

    logging.basicConfig(level=logging.ERROR)
    folder = tempfile.mkdtemp(prefix="bench-soak-log-")
    log_path = os.path.join(folder, "session.mcap")
    runs: dict[str, list[dict]] = {"off": [], "on": []}
    for repeat in range(repeats):  # interleaved, so a change of the machine's load shows
        for name, path in (("off", ""), ("on", log_path)):
            print(f"soak {minutes:g} min, session log {name} ({repeat + 1}/{repeats})", flush=True)
            robot, service = _soak_with_log(minutes, path)
            runs[name].append(
                {
                    "late": robot.late,
                    "robot_p99_us": float(np.percentile(robot.latencies_ns, 99) / 1e3),
                    "compute_p50_us": service.compute.p50_us,
                    "compute_p99_us": service.compute.p99_us,
                    "reply_p99_us": service.reply_latency.p99_us,
                    "after_reply_p50_us": service.telemetry_cost.p50_us,
                    "after_reply_p99_us": service.telemetry_cost.p99_us,
                    "cycles": service.cycles,
                    "log": service.log,
                }
            )
    figures: dict = {"runs": runs}
    size = os.path.getsize(log_path)
    cpu, span = _write_cost(log_path)
    per_min = size / (span / 60.0) / 1e6 if span else float("nan")
    figures["log_mb_per_min"] = per_min
    figures["write_cpu_s_per_min"] = cpu / (span / 60.0) if span else float("nan")
    for key in ("late", "robot_p99_us", "compute_p50_us", "compute_p99_us", "reply_p99_us",
                "after_reply_p50_us", "after_reply_p99_us"):  # fmt: skip
        off = " ".join(f"{r[key]:>8.1f}" for r in runs["off"])
        on = " ".join(f"{r[key]:>8.1f}" for r in runs["on"])
        print(f"  {key:<20} off {off}   on {on}")
    log = runs["on"][-1]["log"]
    print(
        f"  log: {size / 1e6:.1f} MB for {span:.0f} s = {per_min:.2f} MB/min; "
        f"{sum(log['counts'].values())} messages, dropped {log['dropped']}, rejected "
        f"{log['rejected']}, queue high water {log['high_water']}, failed {log['failed']}"
    )
    print(
        f"  write cost (encode + compress + write, one thread): {cpu:.1f} CPU s for "
        f"{span:.0f} s of session = {100 * cpu / span:.1f} % of a core"
    )
    if json_path:
        with open(json_path, "w") as handle:
            json.dump(figures, handle, indent=2, default=str)
    os.unlink(log_path)
    os.rmdir(folder)


def _figures(path: str) -> dict[str, float]:
    with open(path) as handle:
        s = json.load(handle)["service"]
    return {
        "compute p50": s["compute"]["p50_us"],
        "compute p99": s["compute"]["p99_us"],
        "reply p50": s["reply_latency"]["p50_us"],
        "reply p99": s["reply_latency"]["p99_us"],
        "late": s["late"],
    }


def compare(args: argparse.Namespace) -> None:
    """The soak of ``args.against`` (before), then of this tree (after), side by side."""
    common = ["--minutes", str(args.minutes), "--baseline-s", str(args.baseline_s)]
    if args.hog:
        common.append("--hog")
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, src in (("before", args.against), ("after", here)):
            out = os.path.join(tmp, f"{name}.json")
            env = {**os.environ, "PYTHONPATH": os.path.abspath(src)}
            print(f"== {name}: {os.path.abspath(src)}", flush=True)
            subprocess.run([sys.executable, __file__, *common, "--json", out], env=env, check=True)
            figures[name] = _figures(out)
    print("\n                     before      after   after/before")
    for key in figures["before"]:
        b, a = figures["before"][key], figures["after"][key]
        ratio = a / b if b else float("nan")
        print(f"{key:<16} {b:10.1f} {a:10.1f}   {ratio:6.2f}x")


if __name__ == "__main__":
    main()
