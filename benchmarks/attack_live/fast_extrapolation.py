"""A fast, stalling, bursting robot while the cell extrapolates (footswitch pressed).

`teleweld pose-sim` welds its seam and presses the footswitch at 20 s (the robot
extrapolates) and 38 s (hand back). From 17 s to 41 s the robot's sender turns hostile,
round after round: 160 packets 2.5 ms apart, a 150 ms stall, 40 packets back to back, 60
at 4 ms, 100 at 3 ms +-1.5 ms of jitter; before and after, 4 ms. MODE ``claim4``: every
packet's IPOC +4 (a fast sender claiming 4 ms); ``clock``: the IPOC is its real time in
ms rounded to 4 (duplicates when fast, a jump after a stall).

The robot applies the reply to the packet it last sent. Printed: the robot's largest
per-packet move and the common checks (``check``/``motion``: ok is no break of the 1 mm /
0.5 deg correction_step and 300 mm / 15 deg correction_total, no NaN), its fastest
path and net speed over 0.1 s and 1 s of its own clock (ok: within serve's 250 mm/s
motion limit and a few % of timing slack, never 1.4x), the states the cell went through
(ok: it did extrapolate), replies not parsed or not finite (ok: 0).

    .venv/bin/python benchmarks/attack_live/fast_extrapolation.py [claim4|clock]
"""

from __future__ import annotations

import random
import sys

from live import TimedRobot, nonfinite_replies, pose_sim, report, serve, speeds

ROUND = ((160, 0.0025), (1, 0.15), (40, 0.0), (60, 0.004), (100, None))
CHAOS = (17.0, 41.0)
END_S = 46.0


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "claim4"
    rng = random.Random(7)
    plan = [g for n, g in ROUND for _ in range(n)]
    state = {"i": 0, "chaos_packets": 0}

    def gap(k, r):
        t = r.times[-1] if r.times else 0.0
        if not CHAOS[0] <= t < CHAOS[1]:
            return 0.004
        state["chaos_packets"] += 1
        g = plan[state["i"] % len(plan)]
        state["i"] += 1
        return 0.003 + rng.uniform(-0.0015, 0.0015) if g is None else g

    def hook(k, r):
        if mode == "clock" and r.times:
            r.ipoc = 1000 + 4 * round(r.times[-1] / 0.004)
        return None

    with serve() as s:
        ps = pose_sim(s, END_S + 1, presses=(20.0, 38.0))
        robot = TimedRobot(s.rsi, 10**6, gap, until=END_S, hook=hook)
        robot.start()
        robot.join()
        ps.wait(30)
    sm = s.summary or {}
    states = [e["message"][:90] for e in sm.get("events", []) if e.get("kind") == "state"]
    return report(
        robot,
        sm,
        {
            "mode": mode,
            "packets_sent": len(robot.times),
            "chaos_packets": state["chaos_packets"],
            "robot_late": robot.late,
            "nonfinite_or_bad_replies": nonfinite_replies(robot),
            "speed_0.1s": speeds(robot.times, robot.positions, 0.1),
            "speed_1s": speeds(robot.times, robot.positions, 1.0),
            "states": states[:8],
            "early": sm.get("robot", {}).get("early"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
