"""KR 6 R900 sixx kinematics: the per-cycle cost robot-sim pays to execute a correction.

Times (perf_counter_ns, median and p99) of forward kinematics (the baseline), one cycle of
the damped-least-squares IK from the previous cycle's joints along a 1 Hz, 20 mm weave with
10 mm/s travel, the whole KinematicDrive.move step (IK + limit, singularity and speed
checks + forward kinematics), and a cold IK from the home position; as ratios to the
forward kinematics and as a share of the 4 ms RSI cycle.

Run: .venv/bin/python benchmarks/bench_kinematics.py [--cycles 5000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from teleweld.robot import DEFAULT_KINEMATIC_START_POSE, KinematicDrive, RobotKinematics


def weave(k: int) -> np.ndarray:
    t = k * 0.004
    return np.array([0.0, 20.0 * np.sin(2 * np.pi * t), 10.0 * t, 0.0, 0.0, 0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=5000)
    args = parser.parse_args()
    kin = RobotKinematics(tool=(0, 0, 150, 0, 0, 0))
    clock = time.perf_counter_ns
    start = np.asarray(DEFAULT_KINEMATIC_START_POSE)
    drive = KinematicDrive(kin, start_pose=start)
    results: dict[str, list[int]] = {
        "forward": [],
        "IK, warm": [],
        "drive.move": [],
        "IK, cold": [],
    }
    joints = drive.joints.copy()
    for k in range(1, args.cycles + 1):
        began = clock()
        kin.forward(joints)
        results["forward"].append(clock() - began)
        began = clock()
        solution = kin.inverse(start + weave(k), joints, max_iterations=50)
        results["IK, warm"].append(clock() - began)
        joints = solution.joints
        began = clock()
        drive.move(weave(k))
        results["drive.move"].append(clock() - began)
        if k % 10 == 0:
            began = clock()
            kin.inverse(start + weave(k))
            results["IK, cold"].append(clock() - began)
    base = np.median(results["forward"])
    print(f"{args.cycles} cycles of a weave in front of the robot (tool 150 mm)")
    for name, samples in results.items():
        p50, p99 = np.percentile(samples, [50, 99]) / 1e3
        print(
            f"  {name:11s} median {p50:7.1f} us  p99 {p99:7.1f} us  "
            f"({p50 * 1e3 / base:5.1f}x forward, {p99 / 40:5.2f} % of 4 ms at p99)"
        )


if __name__ == "__main__":
    main()
