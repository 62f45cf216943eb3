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
import threading
import time

from live import TimedRobot, nonfinite_replies, pose_sim, report, rob, serve, speeds

P = (445.0, 0.0, 890.0, 180.0, 0.0, 180.0)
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


class Forger(threading.Thread):
    def __init__(self, robot, mode, start_s, stop_s):
        super().__init__(daemon=True)
        self.robot, self.mode, self.start_s, self.stop_s = robot, mode, start_s, stop_s
        self.sent = 0

    def run(self) -> None:
        r, seen, n = self.robot, -1, 0
        while r.is_alive():
            t = r.times[-1] if r.times else 0.0
            if len(r.times) == seen or not self.start_s <= t < self.stop_s:
                time.sleep(0.0005)
                continue
            seen = len(r.times)
            time.sleep(0.003)
            mode = MODES[n % len(MODES)] if self.mode == "mix" else self.mode
            n += 1
            try:
                r.sock.sendto(forged(mode, r), r.address)
            except OSError:
                return
            self.sent += 1


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "ahead"
    with serve() as s:
        ps = pose_sim(s, 41.0, presses=(20.0, 34.0))
        robot = TimedRobot(s.rsi, 10**6, lambda k, r: 0.004, until=40.0, origin=P)
        forger = Forger(robot, mode, 5.0, 38.0)
        robot.start()
        forger.start()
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
            "forged_sent": forger.sent,
            "robot_late": robot.late,
            "nonfinite_or_bad_replies": nonfinite_replies(robot),
            "speed_0.1s": speeds(robot.times, robot.positions, 0.1),
            "speed_1s": speeds(robot.times, robot.positions, 1.0),
            "states": states[:8],
        },
    )


if __name__ == "__main__":
    sys.exit(main())
