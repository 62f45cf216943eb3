"""Issue 12's robot-side attacks on ``teleweld serve``, over real loopback UDP.

An independent robot (:class:`Robot`: the standard library's XML, not teleweld's parser or
formatter) sends ``<Rob>`` on its own schedule, applies each reply that arrives before its
next packet (absolute RKorr: it stands at its session's start + RKorr), counts a late
reply in ``<Delay>`` otherwise, and records where it stood every cycle. Hostile senders
(:class:`Stranger`) run beside it. Every attack returns plain numbers, so the same file
runs against any version of the service::

    PYTHONPATH=<checkout>/src python tests/service/robot_attacks.py

prints one line per attack (the before/after table of the robot-side work is made so).
"""

from __future__ import annotations

import json
import math
import socket
import sys
import threading
import time
import xml.etree.ElementTree as ET

import numpy as np
from service_harness import serving

START = np.array([445.0, 0.0, 900.0, 0.0, 90.0, 0.0])
AXES = "XYZABC"
STEP_MM = 1.0  # serve's default per-cycle correction step (X Y Z)


def rob(ipoc: int, pose, delay: int | str = 0) -> bytes:
    """A KUKA ``<Rob>`` packet (ROS-I / KUKA example layout)."""
    root = ET.Element("Rob", {"Type": "KUKA"})
    attrs = {a: f"{v:.4f}" if isinstance(v, float) and math.isfinite(v) else str(v)
             for a, v in zip(AXES, pose, strict=True)}  # fmt: skip
    ET.SubElement(root, "RIst", attrs)
    ET.SubElement(root, "RSol", attrs)
    ET.SubElement(root, "Delay", {"D": str(delay)})
    ET.SubElement(root, "IPOC").text = str(ipoc)
    return ET.tostring(root)


def rkorr(data: bytes) -> tuple[int, np.ndarray] | None:
    """IPOC and RKorr of a ``<Sen>`` reply (None if it has no RKorr)."""
    root = ET.fromstring(data)
    element = root.find("RKorr")
    if element is None:
        return None
    return int(root.find("IPOC").text), np.array([float(element.get(a)) for a in AXES])


class Robot(threading.Thread):
    """A 4 ms robot that moves to start + RKorr when the reply comes in time."""

    def __init__(self, address, cycles, *, period=0.004, ipoc_step=4, restart_at=None,
                 drop_every=0, delay_at=None, junk_behind=False, pause_at=None,
                 glitch_at=None, absurd_at=None, pause_s=0.3, pause_counts=False,
                 held=None, start_delay=0, delay_value="1000000000000000000",
                 drop_run=None, drop_runs=()):  # fmt: skip
        super().__init__(daemon=True)
        self.address, self.cycles, self.period, self.ipoc_step = address, cycles, period, ipoc_step
        self.restart_at, self.drop_every = restart_at, drop_every
        self.drop_run = drop_run  # (first, count): that many replies in a row taken as lost
        self.drop_runs = tuple(drop_runs) + ((drop_run,) if drop_run is not None else ())
        self.delay_at, self.delay_value = delay_at, delay_value  # one odd <Delay D> at k
        self.pause_at = pause_at  # silent for 0.3 s (under the 0.4 s late limit), no restart
        self.glitch_at = glitch_at  # one packet reports its pose 30 mm off in y
        # one packet reports RIst X = 1e20 (finite, absurd); the next ones too while the
        # service skips them as superseded (a loaded machine): until one of them is answered
        self.absurd_at, self.absurd_sent = absurd_at, 0
        # pause_counts: through the pause RSI runs on (a lost link, not a stall): the IPOC
        # advances with the clock and every missed cycle is a late reply in <Delay>
        self.pause_s, self.pause_counts = pause_s, pause_counts
        # held: a correction the robot holds from an earlier RSI session (start_delay late
        # replies counted in it) when this service first hears from it
        self.held, self.start_delay = held, start_delay
        self.junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if junk_behind else None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.positions: list[np.ndarray] = []
        self.applied: list[bool] = []  # per cycle: a reply came in time and was applied
        self.sent_at: list[float] = []
        self.replies = self.on_time = self.late = self.foreign_replies = 0
        self.first_restart_correction: np.ndarray | None = None
        self.service_drops = 0  # what the kernel dropped at the service's socket (attack())

    def run(self) -> None:
        origin, applied, delay, ipoc = START.copy(), np.zeros(6), self.start_delay, 1000
        if self.held is not None:
            applied = np.array(self.held, dtype=float)
        waiting = None
        absurd = waiting_absurd = False
        t0 = time.perf_counter()
        for k in range(self.cycles):
            wait = t0 + k * self.period - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            got = self._collect(waiting)
            self.applied.append(False)
            if got is not None and waiting_absurd:
                absurd = False  # the service answered an absurd packet (with a hold)
            if waiting is not None:
                lost = any(first <= k < first + count for first, count in self.drop_runs)
                if got is None or lost or (self.drop_every and k % self.drop_every == 0):
                    delay += 1
                    self.late += 1
                else:
                    applied = got
                    self.applied[-1] = True
                    self.on_time += 1
                    if self.first_restart_correction is None and self.restart_at is not None:
                        if k > self.restart_at:  # the first reply it gets, late or not
                            self.first_restart_correction = got.copy()
            if self.restart_at is not None and k == self.restart_at:
                # A KUKA controller restarting RSI is silent for longer than its late limit
                # (100 x 4 ms) and then sends from IPOC 0, standing where it stopped.
                time.sleep(0.6)
                t0 += 0.6
                origin, applied, delay, ipoc = origin + applied, np.zeros(6), 0, 0
                waiting = None
            if self.pause_at is not None and k == self.pause_at:
                time.sleep(self.pause_s)  # the robot still runs RSI: it keeps its correction
                t0 += self.pause_s
                if self.pause_counts:
                    missed = round(self.pause_s / self.period)
                    delay, ipoc, waiting = delay + missed, ipoc + missed * self.ipoc_step, None
            pos = origin + applied
            self.positions.append(pos.copy())
            d = delay
            if self.delay_at is not None and k == self.delay_at:
                d = self.delay_value
            reported = pos.copy()
            if self.glitch_at is not None and k == self.glitch_at:
                reported[1] += 30.0
            absurd = absurd or k == self.absurd_at
            if absurd:
                reported[0] = 1e20
                self.absurd_sent += 1
            waiting_absurd = absurd
            self.sock.sendto(rob(ipoc, reported, d), self.address)
            if self.junk is not None:  # one junk byte queued right behind the robot's packet
                self.junk.sendto(b"\x00", self.address)
            self.sent_at.append(time.perf_counter())
            waiting = ipoc
            ipoc += self.ipoc_step
        # a controller reads its socket on: the replies to its last packets, sent back to
        # back when it ran behind its clock, still count as answered
        end = time.perf_counter() + 10 * self.period
        while time.perf_counter() < end:
            self._collect(waiting)
            time.sleep(self.period / 4)
        self.sock.close()
        if self.junk is not None:
            self.junk.close()

    def _collect(self, waiting):
        found = None
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return found
            self.replies += 1
            parsed = rkorr(data)
            if parsed is not None and parsed[0] == waiting:
                found = parsed[1]

    def max_step(self) -> float:
        """Largest per-cycle move in x, y, z (mm) of the robot, across everything."""
        p = np.array(self.positions)[:, :3]
        return float(np.abs(np.diff(p, axis=0)).max())

    def speed(self) -> float:
        """Largest speed (mm/s) over 0.25 s windows of wall time."""
        p = np.array(self.positions)[:, :3]
        t = np.array(self.sent_at)
        n = max(2, round(0.25 / self.period))
        d = np.linalg.norm(p[n:] - p[:-n], axis=1) / (t[n:] - t[:-n])
        return float(d.max())


def kernel_drops(port: int) -> int:
    """Datagrams the kernel dropped at the loopback UDP socket on ``port`` (its receive
    buffer was full: on a loaded machine the service reads late). From /proc/net/udp's
    ``drops`` column; 0 where there is no such file."""
    try:
        with open("/proc/net/udp", encoding="ascii") as table:
            lines = table.read().splitlines()[1:]
    except OSError:
        return 0
    local = f"0100007F:{port:04X}"
    return sum(int(line.split()[-1]) for line in lines if line.split()[1] == local)


class Stranger(threading.Thread):
    """Another sender: well-formed <Rob> (random pose) or junk, at a rate; counts replies."""

    def __init__(self, address, rate_hz, *, junk=False, pose=None, count=None):
        super().__init__(daemon=True)
        self.address, self.period, self.junk = address, 1.0 / rate_hz, junk
        self.pose, self.count = pose, count
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.stop_flag = threading.Event()
        self.replies = self.sent = 0

    def send_one(self) -> None:
        rng = np.random.default_rng(self.sent)
        if self.junk:
            data = b"\x00"
        else:
            pose = self.pose if self.pose is not None else START + rng.uniform(-50, 50, 6)
            data = rob(7 + 4 * self.sent, pose)
        self.sock.sendto(data, self.address)
        self.sent += 1

    def run(self) -> None:
        t0 = time.perf_counter()
        while not self.stop_flag.is_set() and (self.count is None or self.sent < self.count):
            wait = t0 + self.sent * self.period - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            self.send_one()
            self.drain()
        time.sleep(0.05)
        self.drain()

    def drain(self) -> None:
        while True:
            try:
                self.sock.recv(65536)
            except BlockingIOError:
                return
            self.replies += 1


class Hand(threading.Thread):
    """A pose source at 50 Hz: y = A sin(2 pi t / T) mm (default 60 mm, 1.5 s: 251 mm/s)."""

    def __init__(self, address, amplitude=60.0, period=1.5):
        super().__init__(daemon=True)
        from teleweld.wire import encode_pose

        self.encode, self.address, self.amplitude = encode_pose, address, amplitude
        self.period = period
        self.stop_flag = threading.Event()

    def run(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        t0, k = time.perf_counter(), 0
        while not self.stop_flag.is_set():
            t = 0.02 * k
            wait = t0 + t - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            y = self.amplitude * math.sin(2 * math.pi * t / self.period)
            sock.sendto(self.encode(k, t, (150.0, y, 0.0, 0.0, 15.0, 0.0), "hand"), self.address)
            k += 1
        sock.close()


def config(link=None, tables=None, **rsi):
    """The attacked service's configuration (ephemeral ports, the paper's method); ``link``
    adds to its ``[link]``, ``tables`` are further tables (``{"filter": {...}}``)."""
    from teleweld.service import parse_config

    table = {
        "link": {
            "rsi_port": 0,
            "pose_port": 0,
            "footswitch_port": 0,
            "telemetry": False,
            **(link or {}),
        },
        "extrapolation": {"fit_window_s": 2.0},
        # the paper's method continues a 2 s window (the default refuses one as too short)
        "controller": {"fit_worker": "thread", "method": "paper"},
    }
    if rsi:
        table["rsi"] = rsi
    table.update(tables or {})
    return parse_config(table, source="attack")


def press(address, after_s: float, seq: int = 1) -> threading.Timer:
    """The footswitch pressed once (sent three times, as the pedal does) after a delay."""
    from teleweld.wire import encode_footswitch

    def send():
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for _ in range(3):
                sock.sendto(encode_footswitch(seq, "pedal"), address)

    timer = threading.Timer(after_s, send)
    timer.daemon = True
    return timer


def attack(robot_kwargs, strangers=(), *, hand=True, before_robot=(), rsi=None, amplitude=60.0,
           press_at=None, period=1.5, link=None, tables=None):  # fmt: skip
    """Run one attack; returns (robot, strangers, summary)."""
    with serving(config(link, tables, **(rsi or {}))) as (service, result):
        robot, others = _attack(service, robot_kwargs, strangers, hand, before_robot, amplitude,
                                press_at, period)  # fmt: skip
    return robot, others, result["summary"]


def _attack(service, robot_kwargs, strangers, hand, before_robot, amplitude, press_at, period):
    address = service.addresses["rsi"]
    feeder = Hand(service.addresses["pose"], amplitude, period) if hand else None
    try:
        if feeder is not None:
            feeder.start()
            time.sleep(0.2)
        for stranger_kwargs in before_robot:
            s = Stranger(address, 1000.0, **stranger_kwargs)
            s.send_one()
            time.sleep(0.01)
            s.drain()
        robot = Robot(address, **robot_kwargs)
        others = [Stranger(address, rate, **kw) for rate, kw in strangers]
        for seq, after in enumerate(press_at or (), start=1):
            press(service.addresses["footswitch"], after, seq).start()
        robot.start()
        time.sleep(0.3)
        for s in others:
            s.start()
        robot.join(60)
        for s in others:
            s.stop_flag.set()
            s.join(5)
        robot.service_drops = kernel_drops(address[1])  # before the service closes it
    finally:
        if feeder is not None:
            feeder.stop_flag.set()
    return robot, others


def alarm_kinds(summary) -> list[str]:
    return sorted({a["kind"] for a in summary.alarms})


def run_all() -> dict[str, dict]:
    """Every attack; the numbers each one is judged by."""
    out: dict[str, dict] = {}
    robot, (s,), summary = attack(
        {"cycles": 1250}, [(2000.0, {})], press_at=(2.6, 3.8), amplitude=20.0, period=0.6
    )
    out["stranger at 2 kHz (through a handover)"] = {
        "robot max step mm": robot.max_step(), "stranger replies": s.replies,
        "stranger sent": s.sent, "robot on time": robot.on_time, "robot late": robot.late,
        "extrapolated": any(e["kind"] == "state" and "extrapolating" in e["message"]
                            for e in summary.events),
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 250}, before_robot=[{"pose": (1e308,) * 6}])
    start = summary.start_pose
    out["stranger first (RIst 1e308)"] = {
        "start pose x": None if start is None else start[0],
        "robot max step mm": robot.max_step(), "robot on time": robot.on_time,
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 300, "junk_behind": True})
    out["junk queued behind each packet"] = {
        "robot on time": robot.on_time, "robot late": robot.late, "packets": 300,
    }  # fmt: skip
    robot, (s,), summary = attack({"cycles": 1250}, [(1000.0, {"junk": True})])
    out["junk at 1000/s"] = {
        "robot on time": robot.on_time, "robot late": robot.late, "packets": 1250,
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 500, "restart_at": 250})
    first = robot.first_restart_correction
    out["robot restart (IPOC 0)"] = {
        "first reply |RKorr| mm": None if first is None else float(np.abs(first[:3]).max()),
        "robot max step mm": robot.max_step(), "alarms": alarm_kinds(summary),
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 250, "delay_at": 100})
    out["Delay=1e18"] = {
        "late-limit alarm": "late-limit" in alarm_kinds(summary),
        "summary late": summary.late,
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 1100, "period": 0.00276}, amplitude=100.0)
    out["2.76 ms sender (hand 419 mm/s)"] = {
        "robot speed mm/s": robot.speed(), "alarms": alarm_kinds(summary),
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 250, "ipoc_step": 1})
    out["IPOC +1"] = {
        "ipoc gaps": summary.ipoc_gaps, "alarms": alarm_kinds(summary),
        "events": sorted({e["kind"] for e in summary.events}),
    }  # fmt: skip
    robot, _, summary = attack({"cycles": 500, "drop_every": 7})
    out["lost reply every 7th cycle"] = {"robot max step mm": robot.max_step()}
    return out


if __name__ == "__main__":
    results = run_all()
    for name, values in results.items():
        print(f"{name}: {json.dumps(values, default=str)}")
    sys.exit(0)
