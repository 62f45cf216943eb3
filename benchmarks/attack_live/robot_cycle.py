"""Robots whose packets arrive on odd rhythms: does the robot-cycle alarm tell a 4 ms robot?

Each CASE runs its own `teleweld serve` (configured cycle 4 ms) with a 50 Hz hand, and a
robot sending PACKETS packets on a schedule of arrival intervals, IPOC +STEP each:

* ``steady``     4 ms                                       (a 4 ms robot: no alarm)
* ``burst25``    4 ms, every 0.5 s a 100 ms stall, then 25 packets back to back (catch-up)
* ``burst25f``   the same every 0.2 s                      (still 250 packets/s)
* ``ipo12``      12 ms, IPOC +12                           (IPO: alarm)
* ``slow12``     12 ms, IPOC +4                            (alarm)
* ``slow5``      5 ms, IPOC +4                             (25 % slow: alarm)
* ``fast3``      3 ms, IPOC +4                             (25 % fast: alarm)
* ``alt17``      1 ms / 7 ms alternating                   (250 packets/s: no alarm)
* ``alt17gap``   the same, one IPOC skipped every 100 packets
* ``lumpy8``     4, 4, 4, 20 ms ...                        (8 ms on average: alarm)
* ``second``     steady + a second robot from another port interleaving (no alarm)
* ``forged``     steady + a forged packet (IPOC back / huge) 1 ms after every 10th
* ``restart``    steady, a 0.6 s silence mid-run, then IPOC 0 (no alarm)

Per case: packets answered, replies that came after the robot's next packet was due (late),
reply latency p50/p99/max measured by the robot, whether the service raised robot-cycle and
its measured cycle. A false alarm is robot-cycle where the case says none; a missed alarm
none where it says one.

    .venv/bin/python benchmarks/attack_live/robot_cycle.py [CASE ...]   (default: all)
"""

from __future__ import annotations

import json
import select
import socket
import statistics
import sys
import threading
import time

from live import Hand, brief, parse_reply, rob, serve

PACKETS = 2000
P = (445.0, 0.0, 890.0, 180.0, 0.0, 180.0)


def schedule(case: str) -> tuple[list[float], int]:
    """(interval before each packet, s; IPOC step)."""
    n = PACKETS
    if case in ("steady", "second", "forged", "restart"):
        return [0.004] * n, 4
    if case in ("burst25", "burst25f"):
        every = 125 if case == "burst25" else 50
        out = []
        for k in range(n):
            phase = k % every
            out.append(0.1 if phase == every - 25 else (0.0001 if phase > every - 25 else 0.004))
        return out, 4
    if case == "ipo12":
        return [0.012] * (n // 2), 12
    if case == "slow12":
        return [0.012] * (n // 2), 4
    if case == "slow5":
        return [0.005] * n, 4
    if case == "fast3":
        return [0.003] * n, 4
    if case in ("alt17", "alt17gap"):
        return [0.001 if k % 2 else 0.007 for k in range(n)], 4
    if case == "lumpy8":
        return [0.020 if k % 4 == 3 else 0.004 for k in range(n)], 4
    raise SystemExit(f"unknown case {case!r}")


EXPECT_ALARM = {"ipo12", "slow12", "slow5", "fast3", "lumpy8"}


class Sender(threading.Thread):
    """A robot on a schedule: sends, waits for its reply until the next send, records."""

    def __init__(self, port, case):
        super().__init__(daemon=True)
        self.case = case
        self.intervals, self.step = schedule(case)
        self.address = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sent: dict[int, float] = {}
        self.latency: dict[int, float] = {}
        self.late = 0
        self.applied = [0.0] * 6
        self.forged = 0

    def run(self) -> None:
        ipoc, t = 1000, time.perf_counter()
        for k, dt in enumerate(self.intervals):
            t += dt
            self.wait_until(t)
            if self.case == "restart" and k == PACKETS // 2:
                time.sleep(0.6)
                t = time.perf_counter()
                ipoc = 0
            if self.case == "alt17gap" and k % 100 == 99:
                ipoc += self.step
            pose = [p + a for p, a in zip(P, self.applied, strict=True)]
            self.sent[ipoc] = time.perf_counter()
            self.sock.sendto(rob(ipoc, pose), self.address)
            if self.case == "forged" and k % 10 == 9:
                self.wait_until(time.perf_counter() + 0.001)
                bad = ipoc - 40000 if k % 20 == 9 else ipoc + 10**7
                self.sock.sendto(rob(bad, pose), self.address)
                self.forged += 1
            ipoc += self.step
        self.wait_until(time.perf_counter() + 0.05)
        self.sock.close()

    def wait_until(self, deadline: float) -> None:
        while True:
            left = deadline - time.perf_counter()
            ready, _, _ = select.select([self.sock], [], [], max(0.0, left))
            if ready:
                data = self.sock.recv(65536)
                now = time.perf_counter()
                try:
                    ipoc, _tag, values = parse_reply(data)
                except Exception:
                    continue
                if ipoc in self.sent and ipoc not in self.latency:
                    self.latency[ipoc] = now - self.sent[ipoc]
                    self.applied = values
            elif left <= 0:
                return


class Second(threading.Thread):
    def __init__(self, port, stop):
        super().__init__(daemon=True)
        self.port, self.stop, self.sent = port, stop, 0

    def run(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        ipoc, t = 77, time.perf_counter() + 0.5
        while not self.stop.is_set():
            t += 0.004
            time.sleep(max(0.0, t - time.perf_counter()))
            sock.sendto(
                rob(ipoc, (495.0, 50.0, 840.0, 180.0, 0.0, 180.0)), ("127.0.0.1", self.port)
            )
            ipoc += 4
            self.sent += 1
        sock.close()


def run_case(case: str) -> dict:
    with serve() as s:
        hand = Hand(s.pose, 4 + PACKETS * 0.006)
        robot = Sender(s.rsi, case)
        stop = threading.Event()
        second = Second(s.rsi, stop) if case == "second" else None
        hand.start()
        robot.start()
        if second:
            second.start()
        robot.join()
        stop.set()
    sm = s.summary or {}
    lat = sorted(robot.latency.values())
    sent = list(robot.sent)
    # in time: the reply arrived before the robot's next packet was due (its own cycle)
    nominal = statistics.median(robot.intervals)
    in_time = sum(1 for i in sent if robot.latency.get(i, 1.0) <= nominal)
    cyc = [a for a in sm.get("alarms", []) if a["kind"] == "robot-cycle"]
    raised = bool(cyc)
    return {
        "case": case,
        "sent": len(sent),
        "answered": len(lat),
        "in_time": in_time,
        "unanswered": len(sent) - len(lat),
        "latency_ms": [
            round(1e3 * lat[len(lat) // 2], 3),
            round(1e3 * lat[int(0.99 * len(lat))], 3),
            round(1e3 * lat[-1], 3),
        ]
        if lat
        else None,
        "mean_interval_ms": round(1e3 * sum(robot.intervals) / len(robot.intervals), 3),
        "service_cycle_ms": sm.get("robot", {}).get("cycle_ms"),
        "robot_cycle_alarms": len(cyc),
        "first_alarm": cyc[0]["message"][:110] if cyc else None,
        "expected_alarm": case in EXPECT_ALARM,
        "verdict": "ok"
        if raised == (case in EXPECT_ALARM)
        else ("FALSE ALARM" if raised else "MISSED ALARM"),
        "service": {
            k: v
            for k, v in brief(sm).items()
            if k
            in (
                "packets",
                "replies",
                "late",
                "own_late",
                "superseded",
                "ipoc_gaps",
                "robot",
                "alarms",
            )
        },
        "superseded": sm.get("superseded"),
        "out_of_sequence_forged": robot.forged,
    }


def main() -> int:
    cases = sys.argv[1:] or [
        "steady",
        "burst25",
        "burst25f",
        "ipo12",
        "slow12",
        "slow5",
        "fast3",
        "alt17",
        "alt17gap",
        "lumpy8",
        "second",
        "forged",
        "restart",
    ]
    for case in cases:
        print(json.dumps(run_case(case)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
