"""The footswitch toggled at 1 kHz, and pose datagrams of NaN and huge values, from strangers.

A keyless `teleweld serve` (pose and footswitch on loopback only: any local process may
send) with `teleweld pose-sim` welding and pressing at 20 s (the robot extrapolates);
a 4 ms robot. Attacks, each at 1 kHz from a fresh socket per 100 datagrams:

* 5-12 s (tracking, before 15 s of live input): presses, ``source`` "pedal", seq +1
* 22-28 s (extrapolating): presses, ``source`` rotating over 40 names, seq +1 each
* 28-34 s: "hold" and "press" alternating, ``source`` "gui"
* 34-39 s: ``pose`` datagrams as "camera" with NaN, 1e308, 1e400, -1e6, strings, 5
  values, a far corner of the box, t = 1e300 (beside the camera's own)

Printed: the robot's common checks (ok: no move beyond the 1 mm / 0.5 deg
correction_step, no NaN), its fastest path speed over 0.1 s (ok: within 250 mm/s and a
few %), the largest change of its per-cycle move (mm per cycle^2; serve's 20 m/s^2 is
0.32, judged over cycles whose replies came in time), the state changes and refusals the
cell logged, the footswitch counters (presses taken, refused by reason), and the pose
refusals.

    .venv/bin/python benchmarks/attack_live/pedal_toggle.py
"""

from __future__ import annotations

import itertools
import math
import socket
import sys
import threading
import time

from live import footswitch, report, robot_figures, weld

POSES = (
    "[NaN,0,0,0,0,0]",
    "[1e308,1e308,1e308,1e308,1e308,1e308]",
    "[1e400,0,0,0,0,0]",
    "[-1e6,-1e6,-1e6,0,0,0]",
    '["150","0","0","0","0","0"]',
    "[150,0,0,0,0]",
    "[300,260,148,0,0,0]",
)


def pose(seq: int, i: int) -> bytes:
    t = "1e300" if i % 9 == 8 else f"{time.monotonic():.6f}"
    return (
        f'{{"v":1,"type":"pose","source":"camera","seq":{seq},"t":{t},'
        f'"pose":{POSES[i % len(POSES)]}}}'
    ).encode()


class Attacker(threading.Thread):
    def __init__(self, robot, foot_port, pose_port):
        super().__init__(daemon=True)
        self.robot, self.foot, self.pose = robot, ("127.0.0.1", foot_port), ("127.0.0.1", pose_port)
        self.sent = {"press-tracking": 0, "press-40-sources": 0, "hold-press": 0, "pose": 0}

    def run(self) -> None:
        r, sock, seq0 = self.robot, None, time.time_ns() // 1000
        names = [f"pedal{i}" for i in range(40)]
        for n in itertools.count():
            if not r.is_alive():
                break
            if n % 100 == 0:
                if sock is not None:
                    sock.close()
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            t = r.clock
            seq = seq0 + n
            data = None
            if 5.0 <= t < 12.0:
                data, kind = footswitch(seq, "pedal"), "press-tracking"
            elif 22.0 <= t < 28.0:
                data, kind = footswitch(seq, names[n % 40]), "press-40-sources"
            elif 28.0 <= t < 34.0:
                data, kind = footswitch(seq, "gui", ("hold", "press")[n % 2]), "hold-press"
            if data is not None:
                sock.sendto(data, self.foot)
                self.sent[kind] += 1
            if 34.0 <= t < 39.0:
                sock.sendto(pose(seq, n), self.pose)
                self.sent["pose"] += 1
            time.sleep(0.001)


def worst_accel(robot) -> dict:
    """Largest change of the per-cycle translation between two cycles (mm per cycle^2).

    ``on_time``: over three cycles each with its reply in time (a late reply makes the
    robot stand one cycle and then move, a change the cell did not command); ``all``:
    every three cycles.
    """
    worst = {"on_time": 0.0, "all": 0.0}
    p, late, at = robot.positions, robot.late_cycles, None
    for k in range(2, len(p)):
        d = math.dist([p[k][i] - 2 * p[k - 1][i] + p[k - 2][i] for i in range(3)], [0.0] * 3)
        worst["all"] = max(worst["all"], d)
        if not late & {k, k - 1, k - 2, k + 1} and d > worst["on_time"]:
            worst["on_time"], at = d, k
    out: dict = {k: round(v, 4) for k, v in worst.items()}
    if at is not None:
        out["on_time_at_s"] = round(robot.times[at], 3)
        out["moves_there_mm"] = [
            round(math.dist(p[j][:3], p[j - 1][:3]), 3) for j in range(at - 3, at + 3)
        ]
    return out


def main() -> int:
    s, robot, (attacker,) = weld(
        40.0, (20.0,), attackers=lambda served, r: [Attacker(r, served.footswitch, served.pose)]
    )
    sm = s.summary or {}
    events = sm.get("events", [])
    kinds: dict[str, int] = {}
    for e in events:
        kinds[e["kind"]] = kinds.get(e["kind"], 0) + 1
    fs = sm.get("footswitch", {})
    return report(
        robot,
        sm,
        {
            "attack_sent": attacker.sent,
            **robot_figures(robot),
            "worst_accel_mm_per_cycle2": worst_accel(robot),
            "event_kinds": kinds,
            "states": [
                (round(e["t"], 3), e["message"][:60])
                for e in events
                if e["kind"] in ("state", "hold")
            ][:12],
            "footswitch": {k: fs.get(k) for k in ("received", "presses", "duplicates", "refused")},
            "footswitch_reasons": fs.get("refused_reasons"),
            "pose_malformed_reasons": sm.get("pose", {}).get("malformed_reasons"),
            "pose_rejected_by_filter": sm.get("pose", {}).get("rejected"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
