"""A forger with the robot's address while the robot's replies run late for long stretches.

The 4 ms robot goes deaf every 2 s for RUN cycles (default 100, beyond the 64 replies the
link keys by IPOC): the replies still come but after its deadline, so it applies none of
them, holds what it had and counts each in ``<Delay>``, as a controller whose replies are
all late does. A forger (as in ``spoof_ahead.py``) sends from the robot's own address
3 ms after each of its packets, MODE:

* ``future`` / ``mix`` -- as in ``spoof_ahead.py``
* ``wrap``   -- the robot's next IPOC plus 2**32 and minus 2**32 in turn (the same IPOC
  modulo 2**32, as a 32-bit robot clock would wrap), its true pose
* ``none``   -- no forger (the baseline: the robot's own late runs alone)
* ``robotwrap`` -- no forger: the robot's own IPOC starts 4 s before 2**32 and wraps
  mid-run (a genuine robot's clock), deaf stretches as in the other modes

Printed as by ``spoof_ahead.py``: the robot's per-cycle move against correction_step
(1 mm / 0.5 deg), its speeds, late replies, sessions, states.

    .venv/bin/python benchmarks/attack_live/spoof_stall.py [future|mix|wrap|none|robotwrap] [RUN]
"""

from __future__ import annotations

import sys

import spoof_ahead
from live import Spoofer, TimedRobot, four_ms, report, rob, robot_figures, state_changes, weld
from spoof_ahead import MODES

WRAP = 2**32


def forged(mode: str, n: int, robot) -> bytes:
    pose = robot.position()
    if mode == "wrap":
        return rob(robot.ipoc + (WRAP if n % 2 else -WRAP), pose, delay=robot.delay)
    if mode == "mix":
        mode = MODES[n % len(MODES)]
    return spoof_ahead.forged(mode, robot)


class DeafRobot(TimedRobot):
    """Applies no reply during cycles k with k % 500 >= 500 - run (late, all of them)."""

    run_cycles = 100

    def collect(self, waiting):
        got = super().collect(waiting)
        if self.k % 500 >= 500 - self.run_cycles:
            return None
        return got


class WrapRobot(DeafRobot):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.ipoc = WRAP - 4000

    def packet(self) -> bytes:
        self.ipoc %= WRAP
        return super().packet()


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "future"
    DeafRobot.run_cycles = int(sys.argv[2]) if len(sys.argv) > 2 else 100

    def attack(served, robot):
        if mode in ("robotwrap", "none"):
            return []
        return [Spoofer(robot, lambda n, r: forged(mode, n, r), 3.0, 23.0, 0.003)]

    import live

    live.TimedRobot = WrapRobot if mode == "robotwrap" else DeafRobot
    s, robot, forgers = weld(24.0, (12.0, 20.0), attackers=attack, gap=four_ms)
    return report(
        robot,
        s.summary,
        {
            "mode": mode,
            "deaf_run": DeafRobot.run_cycles,
            **robot_figures(robot, (0.1, 1.0)),
            "forged_sent": forgers[0].sent if forgers else 0,
            "states": state_changes(s.summary),
            "rss_kb": s.rss,
        },
    )


if __name__ == "__main__":
    sys.exit(main())
