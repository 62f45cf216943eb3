"""A second robot from the other address family on the same port number, and robot names.

`teleweld serve` with ``[link] rsi_host = "::"`` (one dual-stack socket: IPv4 senders show
as ``::ffff:a.b.c.d``) and a 50 Hz hand; the 4 ms IPv4 robot applies only the reply to its
own last packet. CASE:

* ``steal``      -- from 3 s to 9 s a second robot on ``::1`` with the *same port number*
  as the live one sends well-formed packets 1 ms before each of the robot's, with the
  robot's next IPOC and a pose 50 mm away (ok: every one foreign, none answered, the
  live robot's replies and motion unaffected, one session)
* ``configured`` -- the same socket, ``[rsi] robot_address = "127.0.0.1"`` and no second
  robot: is the configured IPv4 robot recognised behind the dual-stack socket?
* ``localhost``  -- ``rsi_host`` 127.0.0.1, ``robot_address = "localhost"``: is a robot
  named by its host name recognised?

For the last two "ok" is the robot answered (replies close to its packets) or, if it is
not, ``serve --check`` refusing the configuration (then serve is not run); printed:
replies the robot got, the foreign count, and what ``serve --check`` says about the robot.

    .venv/bin/python benchmarks/attack_live/dual_stack.py [steal|configured|localhost]
"""

from __future__ import annotations

import socket
import sys
import threading
import time

from live import Hand, Robot, check_config, free_ports, report, rob, serve, show, y_travel


class Stealer(threading.Thread):
    def __init__(self, robot, rsi_port):
        super().__init__(daemon=True)
        self.robot, self.rsi_port, self.sent, self.replies = robot, rsi_port, 0, 0

    def run(self) -> None:
        r = self.robot
        sock = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
        sock.bind(("::1", r.sock.getsockname()[1]))  # the live robot's port number
        sock.setblocking(False)
        seen = -1
        while r.is_alive():
            if r.k == seen or not 750 <= r.k < 2250:
                time.sleep(0.0005)
                continue
            seen = r.k
            time.sleep(0.003)
            pose = r.position()
            data = rob(r.ipoc, [pose[0] + 50.0, *pose[1:]], delay=r.delay)
            sock.sendto(data, ("::1", self.rsi_port))
            self.sent += 1
            try:
                while sock.recv(65536):
                    self.replies += 1
            except BlockingIOError:
                pass
        sock.close()


def main() -> int:
    case = sys.argv[1] if len(sys.argv) > 1 else "steal"
    link, extra = {  # keys of the [link] table, other tables
        "steal": ('rsi_host = "::"\n', ""),
        "configured": ('rsi_host = "::"\n', '[rsi]\nrobot_address = "127.0.0.1"\n'),
        "localhost": ("", '[rsi]\nrobot_address = "localhost"\n'),
    }[case]
    ports = free_ports(4)
    check = check_config(extra, link=link, ports=ports)
    robot_line = [x for x in check.stdout.splitlines() if x.startswith(("robot:", "RSI:"))]
    if check.returncode:  # the configuration is refused: serve would not start either
        return show(
            {
                "case": case,
                "check_exit": check.returncode,
                "check_says": check.stderr.strip().splitlines()[-1:],
            }
        )
    with serve(extra, link=link, ports=ports) as s:
        hand = Hand(s.pose, 10.0)
        robot = Robot(s.rsi, 2500)
        stealer = Stealer(robot, s.rsi) if case == "steal" else None
        hand.start()
        robot.start()
        if stealer:
            stealer.start()
        robot.join()
    sm = s.summary or {}
    return report(
        robot,
        sm,
        {
            "case": case,
            "check_says": robot_line,
            "check_exit": check.returncode,
            "robot_sent": robot.k + 1,
            "robot_replies": len(robot.replies),
            "robot_late": robot.late,
            "y_travel_mm": round(y_travel(robot.replies, 0, 2500), 1),
            "stealer_sent": stealer.sent if stealer else 0,
            "stealer_got_replies": stealer.replies if stealer else 0,
            "foreign": sm.get("robot", {}).get("foreign"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
