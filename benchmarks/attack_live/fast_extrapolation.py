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

from live import report, robot_figures, state_changes, weld

ROUND = ((160, 0.0025), (1, 0.15), (40, 0.0), (60, 0.004), (100, None))
CHAOS = (17.0, 41.0)
END_S = 46.0


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "claim4"
    rng = random.Random(7)
    plan = [g for n, g in ROUND for _ in range(n)]
    state = {"i": 0, "chaos_packets": 0}

    def gap(k, r):
        if not CHAOS[0] <= r.clock < CHAOS[1]:
            return 0.004
        state["chaos_packets"] += 1
        g = plan[state["i"] % len(plan)]
        state["i"] += 1
        return 0.003 + rng.uniform(-0.0015, 0.0015) if g is None else g

    def hook(k, r):
        if mode == "clock":
            r.ipoc = 1000 + 4 * round(r.clock / 0.004)
        return None

    s, robot, _ = weld(END_S, (20.0, 38.0), gap=gap, hook=hook)
    return report(
        robot,
        s.summary,
        {
            "mode": mode,
            **robot_figures(robot, (0.1, 1.0)),
            "chaos_packets": state["chaos_packets"],
            "states": state_changes(s.summary),
            "early": (s.summary or {}).get("robot", {}).get("early"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
