"""Does the KR 6 R900 sixx's IK fit in the demo's 4 ms RSI cycle? Against the bare stand-in.

The demo's robot simulator executes each cycle's correction either on the joints (damped
least-squares IK warm-started from the last cycle's joints, limit-switch, singularity and
axis-speed checks, forward kinematics for RIst: ``KinematicDrive.move``) or, as the bare
stand-in, by adding it to the start pose. This script drives both along the demo's own
commanded path (the offline session of the demo's 90 s Christmas-tree seam, presses at 30
and 72 s, placed at the demo robot's start pose) and prints the per-cycle cost, median and
p99, of each, measured interleaved in the same run, and the IK's share of the 4 ms cycle:
wall time (what the cycle's deadline sees) and the thread's CPU time (the work itself,
without the time the OS gave the core to another process), first at normal priority, then
under ``SCHED_FIFO`` as the demo runs its robot simulator (where the OS permits it).

``--loopback S`` also runs the real :class:`~teleweld.robot.RobotSimulator` for S seconds
per mode against a reference sensor peer on loopback UDP that replays the same
corrections, and prints the cost the simulator measured itself per cycle (``step_ns``),
its late replies and its own overruns. ``--hog N`` keeps N busy processes running
meanwhile (the machine is shared; a loaded core is the case that matters).

Run: .venv/bin/python benchmarks/bench_demo_robot.py [--seconds 90] [--loopback 20] [--hog 1]
"""

from __future__ import annotations

import argparse
import gc
import os
import subprocess
import sys
import time

import numpy as np

from teleweld.robot import (
    CorrectionLimits,
    KinematicDrive,
    RobotKinematics,
    RobotSimulator,
    RsiReferencePeer,
)
from teleweld.service._realtime import set_realtime
from teleweld.session import ROBOT_START_POSE, SessionWelder, robot_path, simulate_welder_session

CYCLE_S = 0.004
REALTIME_PRIORITY = 10  # the demo's


def demo_corrections(seconds: float) -> np.ndarray:
    """The corrections of the demo's seam, one row per 4 ms cycle (mm, deg)."""
    presses = (30.0, 72.0) if seconds >= 90 else ()
    welder = SessionWelder(
        pattern="christmas-tree", duration_s=seconds, handover_times=presses[0::2], seed=0
    )
    session = simulate_welder_session(welder, presses)
    path = robot_path(session.command, session.start_pose, ROBOT_START_POSE)
    return path - np.asarray(ROBOT_START_POSE)


def in_process(corrections: np.ndarray) -> dict[str, np.ndarray]:
    """Per-cycle cost (ns) of the stand-in's addition and of the joint drive, interleaved.

    Each as the simulator computes it in a cycle; wall (perf_counter) and CPU (thread time).
    """
    wall, cpu = time.perf_counter_ns, time.thread_time_ns
    start = ROBOT_START_POSE
    drive = KinematicDrive(RobotKinematics(), start_pose=start, cycle_time=CYCLE_S)
    costs: dict[str, list[int]] = {k: [] for k in ("bare", "bare cpu", "joints", "joints cpu")}
    held = 0
    for k, row in enumerate(corrections):
        if k % 50 == 0:  # a breath between timings: a busy loop under SCHED_FIFO would be
            time.sleep(0.001)  # paused by the kernel's RT throttle (50 ms in every second)
        total = [float(v) for v in row]
        began, began_cpu = wall(), cpu()
        pose = [p + c for p, c in zip(start, total, strict=True)]
        costs["bare"].append(wall() - began)
        costs["bare cpu"].append(cpu() - began_cpu)
        began, began_cpu = wall(), cpu()
        target = [p + c for p, c in zip(start, total, strict=True)]
        stop = drive.move(total)
        pose, angles = list(drive.pose), list(drive.joints)
        costs["joints"].append(wall() - began)
        costs["joints cpu"].append(cpu() - began_cpu)
        held += stop is not None
        del pose, angles, target
    print(f"  the joint drive held {held} of {len(corrections)} cycles")
    return {
        "stand-in, wall": np.array(costs["bare"]),
        "joints (IK + checks + FK), wall": np.array(costs["joints"]),
        "stand-in, CPU": np.array(costs["bare cpu"]),
        "joints (IK + checks + FK), CPU": np.array(costs["joints cpu"]),
    }


def print_costs(results: dict[str, np.ndarray]) -> None:
    for name, samples in results.items():
        base = np.median(results[name.replace("joints (IK + checks + FK)", "stand-in")])
        p50, p99 = np.percentile(samples, [50, 99]) / 1e3
        print(
            f"    {name:31s} median {p50:7.2f} us  p99 {p99:7.2f} us  max "
            f"{samples.max() / 1e3:8.1f} us  ({p50 * 1e3 / max(base, 1.0):6.1f}x the stand-in; "
            f"p99 {p99 / (CYCLE_S * 1e6) * 100:6.2f} % of the 4 ms cycle)"
        )


def loopback(corrections: np.ndarray, seconds: float) -> None:
    """The real simulator, both modes, against a peer replaying the corrections."""
    n = len(corrections)

    def command(packet):
        return tuple(corrections[min(packet.ipoc // 4, n - 1)])

    for name, kinematics in (("stand-in", None), ("joints", RobotKinematics())):
        with RsiReferencePeer(command, limits=CorrectionLimits(total=300.0, step=5.0)) as peer:
            peer.start(idle_timeout=3.0)
            sim = RobotSimulator(
                port=peer.address[1],
                duration=seconds,
                start_pose=ROBOT_START_POSE,
                correction_limit=300.0,
                kinematics=kinematics,
                on_fault="hold",
                max_late=10**9,
            )
            result = sim.run()
        p50, p99 = np.percentile(result.step_ns, [50, 99]) / 1e3
        print(
            f"  loopback {name:8s} {result.cycles} cycles: step median {p50:6.1f} us, p99 "
            f"{p99:6.1f} us, max {result.step_ns.max() / 1e3:7.1f} us; late {result.late}, "
            f"own overruns {result.overruns}, held {int(result.held.sum())}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=90.0, help="length of the seam")
    parser.add_argument("--loopback", type=float, default=0.0, help="seconds per mode on UDP")
    parser.add_argument("--hog", type=int, default=0, help="busy processes meanwhile")
    args = parser.parse_args()
    corrections = demo_corrections(args.seconds)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.hog)]
    try:
        print(
            f"{len(corrections)} cycles of the demo's seam ({args.seconds:g} s), "
            f"{args.hog} CPU hog(s) running"
        )
        print("  normal priority:")
        print_costs(in_process(corrections))
        refused = set_realtime(REALTIME_PRIORITY)
        if refused is None:
            print(f"  SCHED_FIFO {REALTIME_PRIORITY}, no cyclic GC, as the demo's robot simulator:")
            gc.collect()
            gc.disable()
            print_costs(in_process(corrections))
            gc.enable()
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        else:
            print(f"  SCHED_FIFO refused here ({refused})")
        if args.loopback > 0:
            loopback(corrections, args.loopback)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


if __name__ == "__main__":
    main()
