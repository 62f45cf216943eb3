"""The page's HOLD while another local process floods the footswitch port (keyless cell).

A keyless ``teleweld serve`` and ``teleweld gui`` (their page channel at its default place,
named after the footswitch port), a 50 Hz hand, a 4 ms robot. From 3 s to 8 s a flooder
(another process) sends presses as fast as Python sends, from a fresh socket every 40
datagrams (no address is refused 50 times), with fresh sources and seqs (or at RATE per
second). At 5 s the page
sends its HOLD; at 6 s and at 8.5 s (the flood over) a forger sends a press from another
socket with the page's own source name ``gui`` (3 copies, a new seq); at 10 s the page
presses its footswitch.

MODE ``flood`` (default): the HOLD is the page's button through the GUI server
(``POST /api/hold``, which goes over the page channel); ``quiet``: the same without the
flood (the control); ``udp``: the flood, and the HOLD sent the way the page sent it before
the page channel (a plain datagram to the footswitch port, source ``gui``), which is what
any other local sender still has.

Printed: the hold events in the service's cycles, read from its telemetry (a copy port):
``hold_latency_cycles`` from the last cycle before the HOLD was sent to the cycle of "hold
requested" (ok: a cycle or two, the same in ``flood`` as in ``quiet``; the HTTP request
to the GUI server is in it), the refusals of the forged presses, the robot's RKorr Y
travel before the hold, while held (from the robot's cycle at which the telemetry said
"stands still" to the page's press, and from the second forged press on; ok: 0, but on a
loaded machine whose replies were late the link's catch-up still brings the robot to the
standing command after "stands still": ``y_at`` shows where it was at each mark) and after
the page's press (ok: > 0), and the footswitch counters (the page channel's under
``page_channel``; ``releases_refused``: plain presses that did not release the hold).

    .venv/bin/python benchmarks/attack_live/hold_under_flood.py [MODE [RATE [REPLIES]]]

REPLIES: a JSON file to write every reply the robot received to, as (cycle, ipoc, y).
"""

from __future__ import annotations

import json
import multiprocessing
import re
import socket
import sys
import threading
import time

import httpx
from live import Hand, Robot, footswitch, free_ports, gui, report, serve, y_travel

CYCLE_S = 0.004


class Flooder(multiprocessing.Process):
    """Another local process (not a thread: the robot's and the hand's threads keep the GIL)."""

    def __init__(self, port, stop_at, rate):
        super().__init__(daemon=True)
        self.address, self.stop_at, self.rate = ("127.0.0.1", port), stop_at, rate
        self.count = multiprocessing.Value("q", 0)

    @property
    def sent(self) -> int:
        return self.count.value

    def run(self) -> None:
        sock, seq, t0, sent = None, time.time_ns() // 1000, time.time(), 0
        while (now := time.time()) < self.stop_at:
            if self.rate and sent > (now - t0) * self.rate:
                time.sleep(0.0005)
                continue
            if sent % 40 == 0:
                if sock is not None:
                    sock.close()
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                sock.sendto(footswitch(seq + sent, f"s{sent % 7}"), self.address)
            except OSError:
                pass
            sent += 1
        self.count.value = sent
        if sock is not None:
            sock.close()


def forge(port: int, seq: int) -> None:
    """A press from another local process, with the page's own source name."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for _ in range(3):
            s.sendto(footswitch(seq, "gui"), ("127.0.0.1", port))


class Telemetry(threading.Thread):
    """The service's telemetry copy: its latest cycle, and the cycle of each hold event."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.2)
        self.cycle, self.holds, self.done, self.robot = 0, [], False, None

    def run(self) -> None:
        while not self.done:
            try:
                message = json.loads(self.sock.recv(65536))
            except (TimeoutError, ValueError):
                continue
            self.cycle = max(self.cycle, message.get("cycle", 0))
            for e in message.get("events", []):
                if e.get("kind") == "hold":
                    k = None if self.robot is None else self.robot.k  # the robot's cycle now
                    self.holds.append((message["cycle"], k, e.get("message", "")[:40]))
        self.sock.close()


class Page:
    """The operator page's two buttons, through the running ``teleweld gui``'s API."""

    def __init__(self, base: str) -> None:
        self.base, self.client = base, httpx.Client(timeout=10)
        for _ in range(100):
            try:
                text = self.client.get(base + "/").text
                break
            except httpx.HTTPError:
                time.sleep(0.2)
        token = re.search(r'name="teleweld-token" content="([^"]+)"', text).group(1)
        self.headers = {"Content-Type": "application/json", "X-Teleweld-Token": token}

    def post(self, what: str) -> int:
        return self.client.post(f"{self.base}/api/{what}", headers=self.headers).status_code

    def status(self) -> dict:
        return self.client.get(self.base + "/api/status", headers=self.headers).json()


def y_at(replies, k) -> float | None:
    """RKorr Y of the last reply the robot had by its cycle ``k``."""
    ys = [v[1] for kk, _i, _t, v in replies if kk <= k]
    return round(ys[-1], 2) if ys else None


def wait_until(t0: float, t: float) -> None:
    time.sleep(max(0.0, t0 + t - time.perf_counter()))


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "flood"
    rate = float(sys.argv[2]) if len(sys.argv) > 2 else 0.0
    marks, posted, cycles = {}, {}, {}
    http, copy = free_ports(2)
    telemetry = Telemetry(copy)
    telemetry.start()
    with serve(f"telemetry_copy_port = {copy}\n") as s:
        gui_proc = gui(s, http)
        try:
            page = Page(f"http://127.0.0.1:{http}")
            hand = Hand(s.pose, 13.0)
            robot = Robot(s.rsi, 3000)
            telemetry.robot = robot
            hand.start()
            robot.start()
            t0 = time.perf_counter()
            flooder = Flooder(s.footswitch, time.time() + 8.0, rate)
            wait_until(t0, 3.0)
            if mode != "quiet":
                flooder.start()
            wait_until(t0, 5.0)
            marks["hold"] = robot.k
            cycles["hold_sent"] = telemetry.cycle
            if mode == "udp":  # the page's old way, a plain datagram
                forge_hold = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                for _ in range(3):
                    forge_hold.sendto(footswitch(77, "gui", "hold"), ("127.0.0.1", s.footswitch))
                forge_hold.close()
            else:
                posted["hold"] = page.post("hold")
            cycles["hold_sent_returned"] = telemetry.cycle
            wait_until(t0, 6.0)
            marks["forged_1"] = robot.k
            forge(s.footswitch, 1001)
            wait_until(t0, 8.5)
            marks["forged_2"] = robot.k
            forge(s.footswitch, 1002)
            wait_until(t0, 10.0)
            marks["release"] = robot.k
            cycles["release_sent"] = telemetry.cycle
            posted["release"] = page.post("footswitch")
            gui_status = page.status()
            robot.join()
            if flooder.pid is not None:
                flooder.join()
        finally:
            gui_proc.terminate()
            gui_proc.wait(10)
            telemetry.done = True
    if len(sys.argv) > 3:  # a file for every reply the robot received: (cycle, ipoc, y)
        with open(sys.argv[3], "w") as f:
            json.dump([(k, i, v[1]) for k, i, _t, v in robot.replies], f)
    sm = s.summary or {}
    fs = sm.get("footswitch", {})
    events = [e for e in sm.get("events", []) if e["kind"] in ("hold", "refused")]
    stays = [e for e in events if e["message"].startswith("the hold stays")]
    # from the robot's cycle at which the telemetry said "stands still" (10 cycles later:
    # replies in flight), else from the first forged press
    stood = [k for _c, k, m in telemetry.holds if m.startswith("the robot stands still")]
    still = stood[0] + 10 if stood and stood[0] is not None else marks["forged_1"]
    marks["standstill"] = still
    return report(
        robot,
        sm,
        {
            "mode": mode,
            "flood_sent": flooder.sent,
            "flood_rate_per_s": rate or "as fast as Python sends",
            "robot_cycles_at": marks,
            "page_posts": posted,
            "hold_events": [
                (round(e["t"], 3), round(e["t"] / CYCLE_S), e["message"][:60])
                for e in events
                if e["kind"] == "hold"
            ],
            "service_cycles_at": cycles,
            "hold_events_by_telemetry": telemetry.holds,
            "hold_latency_cycles": (
                telemetry.holds[0][0] - cycles["hold_sent"] if telemetry.holds else None
            ),
            "hold_stays_refusals": len(stays),
            "hold_stays_first": [(round(e["t"], 3), e["message"][:100]) for e in stays[:2]],
            "other_refusals": len([e for e in events if e["kind"] == "refused"]) - len(stays),
            "y_travel_before_hold": round(
                y_travel(robot.replies, marks["hold"] - 250, marks["hold"]), 1
            ),
            "y_travel_held": round(y_travel(robot.replies, still, marks["release"]), 1),
            "y_travel_forged_2_to_release": round(
                y_travel(robot.replies, marks["forged_2"], marks["release"]), 1
            ),
            "y_at": {name: y_at(robot.replies, k) for name, k in marks.items()},
            "y_travel_after_page_press": round(
                y_travel(robot.replies, marks["release"], marks["release"] + 500), 1
            ),
            "footswitch": {
                k: fs.get(k) for k in ("received", "presses", "refused", "releases_refused")
            },
            "footswitch_reasons": fs.get("refused_reasons"),
            "page_channel": fs.get("page"),
            "gui_footswitch_via_page": gui_status.get("footswitch_via_page"),
        },
    )


if __name__ == "__main__":
    sys.exit(main())
