"""Packets forged with the robot's own address (a LAN spoofer) during a weld with extrapolation.

`teleweld pose-sim` welds and presses the footswitch at 20 s and 34 s; the 4 ms robot
applies only the reply to its own last packet. From 5 s to 38 s a forger sends from the
robot's very socket (the same address and port, as a spoofed source) about 3 ms after
each of the robot's packets, so 1 ms before the robot's next one, in MODE:

* ``ahead``   -- the robot's next IPOC, its true pose (the forger takes the robot's step)
* ``far``     -- the robot's next IPOC, a pose 100 mm away
* ``dup``     -- the IPOC the robot just sent again, its true pose
* ``future``  -- the robot's IPOC + 400 (0.4 s ahead, under the session jump), true pose
* ``mix``     -- each of the above in turn

Printed: the robot's per-cycle move and common checks (ok: within correction_step 1 mm /
0.5 deg, no NaN, no total beyond 300 mm), its fastest path speed over 0.1 s and 1 s (ok:
within the 250 mm/s motion limit plus a few %), how many of its own packets it got no
reply to in time (``robot_late``; ok: few), new robot sessions (ok: none; a new session
would zero the correction: a jump), and the states the cell went through.

    .venv/bin/python benchmarks/attack_live/spoof_ahead.py [ahead|far|dup|future|mix]
"""

from __future__ import annotations

import sys

from live import Spoofer, report, rob, robot_figures, state_changes, weld

MODES = ("ahead", "far", "dup", "future")


def forged(mode: str, robot) -> bytes:
    pose = robot.position()
    if mode == "ahead":
        return rob(robot.ipoc, pose, delay=robot.delay)
    if mode == "far":
        return rob(robot.ipoc, [pose[0] + 100.0, *pose[1:]], delay=robot.delay)
    if mode == "dup":
        return rob(robot.ipoc - 4, pose, delay=robot.delay)
    return rob(robot.ipoc + 400, pose, delay=robot.delay)


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "ahead"

    def make(n, r):
        return forged(MODES[n % len(MODES)] if mode == "mix" else mode, r)

    def attack(served, robot):
        return [Spoofer(robot, make, 5.0, 38.0, 0.003)]

    s, robot, (forger,) = weld(40.0, (20.0, 34.0), attackers=attack)
    return report(
        robot,
        s.summary,
        {
            "mode": mode,
            **robot_figures(robot, (0.1, 1.0)),
            "forged_sent": forger.sent,
            "states": state_changes(s.summary),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
