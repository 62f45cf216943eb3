"""The page's HOLD while another local process floods the footswitch port (keyless cell).

docs/security.md: "A HOLD is never cut (stopping must always work)". Without a key every
plain footswitch sender shares one bucket (100 datagrams/s, burst 10), and a never-admitted
address with more than 50 refusals a second is shunned. A 50 Hz hand drives a 4 ms robot;
from 3 s a flooder sends presses as fast as Python sends, from a fresh socket every 40
datagrams (no address is refused 50 times), with fresh sources and seqs (or at RATE per
second, below what the service drains, so the kernel drops none). At 5 s the page
sends its HOLD as it does (3 copies, source "gui", one socket). MODE ``flood`` or
``quiet`` (the same HOLD without the flood: the control).

Printed: whether and when the cell took the hold (its ``hold`` events; ok: "hold
requested" within a cycle or two of 5 s in both modes), the robot's RKorr Y travel
before the hold and from 0.5 s after it (ok: 0 once held), the footswitch counters.

    .venv/bin/python benchmarks/attack_live/hold_under_flood.py [flood|quiet] [RATE]
"""

from __future__ import annotations

import json
import socket
import sys
import threading
import time

from live import Hand, Robot, report, serve, y_travel


def press(seq: int, source: str, action: str = "press") -> bytes:
    body = {"v": 1, "type": "footswitch", "seq": seq, "source": source, "action": action}
    return json.dumps(body).encode()


class Flooder(threading.Thread):
    def __init__(self, port, stop_at, rate):
        super().__init__(daemon=True)
        self.address, self.stop_at, self.sent = ("127.0.0.1", port), stop_at, 0
        self.rate = rate

    def run(self) -> None:
        sock, seq, t0 = None, time.time_ns() // 1000, time.perf_counter()
        while (now := time.perf_counter()) < self.stop_at:
            if self.rate and self.sent > (now - t0) * self.rate:
                time.sleep(0.0005)
                continue
            if self.sent % 40 == 0:
                if sock is not None:
                    sock.close()
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.sendto(press(seq + self.sent, f"s{self.sent % 7}"), self.address)
            self.sent += 1
        if sock is not None:
            sock.close()


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "flood"
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
    with serve() as s:
        hand = Hand(s.pose, 10.0)
        robot = Robot(s.rsi, 2250)
        hand.start()
        robot.start()
        t0 = time.perf_counter()
        time.sleep(3.0)
        flooder = Flooder(s.footswitch, t0 + 8.0, rate)
        if mode == "flood":
            flooder.start()
        time.sleep(2.0)
        k_hold = robot.k
        page = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(3):
            page.sendto(press(77, "gui", "hold"), ("127.0.0.1", s.footswitch))
        page.close()
        robot.join()
    sm = s.summary or {}
    fs = sm.get("footswitch", {})
    return report(
        robot,
        sm,
        {
            "mode": mode,
            "flood_sent": flooder.sent,
            "flood_rate_per_s": rate or "as fast as Python sends",
            "hold_sent_at_cycle": k_hold,
            "hold_events": [
                (round(e["t"], 3), e["message"][:50])
                for e in sm.get("events", [])
                if e["kind"] == "hold"
            ],
            "y_travel_before_hold": round(y_travel(robot.replies, k_hold - 250, k_hold), 1),
            "y_travel_after_hold": round(y_travel(robot.replies, k_hold + 125, 2250), 1),
            "footswitch": {k: fs.get(k) for k in ("received", "presses", "refused")},
            "footswitch_reasons": fs.get("refused_reasons"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
