"""A hostile camera around the rejoin: while tracking, in the rejoin blend, in a hold release.

The camera (one socket, the cell's only pose sender) streams y = 60 sin at 50 Hz, then goes
silent (lost) and comes back 200 mm away; the robot's hold is requested and released by
footswitch datagrams. In three windows -- tracking, the rejoin blend after the return, the
hold and its release -- the camera turns hostile in one MODE:

* ``clean``      no injection (the baseline, same timeline)
* ``alternate``  every datagram alternates between two far corners of the box
* ``nan``        beside each genuine frame: NaN, Infinity, 1e308, 1e999, strings, 7 values
* ``burst``      every 100 ms, 1000 datagrams within 10 ms, random poses in the box
* ``stale``      beside each genuine frame: far poses stamped 10 s old, 1000 s ahead, -1e300
* ``dup``        beside each genuine frame: a far pose with the same ``seq``
* ``edge``       the hand on the box's walls, just outside, far outside (1e5 mm)
* ``all``        every hostile datagram above, mixed

The robot (4 ms, absolute RKorr) records every reply. Per window: how many replies, the
largest per-cycle step and per-cycle change of step (translation norm, mm; angles, deg),
compared with serve's default limits: step 1 mm / 0.5 deg, total 300 mm / 15 deg,
acceleration 20 m/s² (0.32 mm per cycle²) and 5000 deg/s² (0.08 deg per cycle²).

    .venv/bin/python benchmarks/attack_live/hostile_camera.py [MODE] [keyed]
"""

from __future__ import annotations

import json
import math
import random
import socket
import sys
import threading
import time

from live import Robot, brief, check_motion, check_replies, seal, serve

KEY = bytes(range(32))
ACC_XYZ = 20000.0 * 0.004**2  # mm per cycle², the limiter's default
ACC_ABC = 5000.0 * 0.004**2  # deg per cycle²
TOL = 1.5e-4
# the timeline (s after the camera starts): windows where the camera turns hostile
TRACK = (2.0, 3.0)
LOST = (3.2, 3.6)
BLEND = (3.65, 5.2)
HOLD_AT, RELEASE_AT = 6.0, 7.0
HOLD = (6.2, 8.2)
END = 10.0
FAR = 200.0  # how far (y, mm) the hand comes back
A = (20.0, -250.0, -140.0, 0.0, 0.0, 0.0)
B = (280.0, 250.0, 140.0, 0.0, 0.0, 0.0)


class Camera(threading.Thread):
    """The cell's camera: a 50 Hz sine, lost, back far away, hostile in the windows."""

    def __init__(self, port, mode, key=None):
        super().__init__(daemon=True)
        self.address, self.mode, self.key = ("127.0.0.1", port), mode, key
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self.seq = time.time_ns() // 1000
        self.sent = {"genuine": 0, "hostile": 0, "send_errors": 0}
        self.rng = random.Random(7)
        self.t0 = 0.0
        self.last_burst = -1.0

    def send(self, body: str, hostile: bool) -> None:
        data = body.encode()
        if self.key is not None:
            data = seal(self.key, "pose", data)
        try:
            self.sock.sendto(data, self.address)
            self.sent["hostile" if hostile else "genuine"] += 1
        except OSError:
            self.sent["send_errors"] += 1

    def pose(self, seq, t, pose, raw=None) -> str:
        values = raw if raw is not None else json.dumps([round(v, 4) for v in pose])
        return f'{{"v":1,"type":"pose","source":"camera","seq":{seq},"t":{t},"pose":{values}}}'

    def genuine(self, t: float) -> tuple[float, ...]:
        y = 60.0 * math.sin(2 * math.pi * t / 1.5) + (FAR if t >= LOST[1] else 0.0)
        return (150.0, y, 0.0, 0.0, 0.0, 0.0)

    def hostile_now(self, t: float) -> bool:
        if self.mode == "clean":
            return False
        return any(a <= t < b for a, b in (TRACK, BLEND, HOLD))

    def run(self) -> None:
        self.t0 = t0 = time.perf_counter()
        n = 0
        alt = False
        while (t := time.perf_counter() - t0) < END:
            n += 1
            if LOST[0] <= t < LOST[1]:
                time.sleep(max(0.0, t0 + n * 0.02 - time.perf_counter()))
                continue
            hostile = self.hostile_now(t)
            if hostile and self.mode == "alternate":
                alt = not alt
                self.seq += 1
                self.send(self.pose(self.seq, round(t, 6), A if alt else B), True)
            elif hostile and self.mode == "edge":
                self.seq += 1
                self.send(self.pose(self.seq, round(t, 6), self.edge(n)), True)
            else:
                self.seq += 1
                self.send(self.pose(self.seq, round(t, 6), self.genuine(t)), False)
                if hostile:
                    self.inject(t)
            time.sleep(max(0.0, t0 + n * 0.02 - time.perf_counter()))
        self.sock.close()

    def edge(self, n: int) -> tuple[float, ...]:
        walls = [
            (0.0, 0.0, 0.0),
            (300.0, 0.0, 0.0),
            (150.0, 263.5, 0.0),
            (150.0, -263.5, 0.0),
            (150.0, 0.0, 148.0),
            (150.0, 0.0, -148.0),
            (300.0, 263.5, 148.0),
            (-0.001, -263.501, -148.001),
            (350.0, 300.0, 200.0),
            (1e5, 0.0, 0.0),
        ]
        x, y, z = walls[(n // 5) % len(walls)]
        return (x, y, z, 0.0, 0.0, 0.0)

    def inject(self, t: float) -> None:
        mode = self.mode
        far = json.dumps(list(B))
        if mode in ("nan", "all"):
            for raw in (
                "[NaN,0,0,0,0,0]",
                "[150,Infinity,0,0,0,0]",
                "[150,-Infinity,0,0,0,0]",
                "[1e308,1e308,1e308,0,0,0]",
                "[150,1e999,0,0,0,0]",
                '[150,"0",0,0,0,0]',
                "[150,0,0,0,0,0,0]",
                "[150,0,0,0,0]",
                "[150,0,0,1e6,1e6,1e6]",
                "[true,0,0,0,0,0]",
                "null",
            ):
                self.seq += 1
                self.send(self.pose(self.seq, round(t, 6), None, raw), True)
            self.seq += 1
            self.send(
                f'{{"v":1,"type":"pose","source":"camera","seq":{self.seq},"t":NaN,"pose":{far}}}',
                True,
            )
        if mode in ("stale", "all"):
            for tt in (round(t - 10.0, 6), round(t + 1000.0, 6), -1e300, 1e300):
                self.seq += 1
                self.send(self.pose(self.seq, tt, B), True)
        if mode in ("dup", "all"):
            self.send(self.pose(self.seq, round(t, 6), B), True)  # the genuine frame's seq
            self.send(self.pose(self.seq - 1, round(t, 6), A), True)
        if mode in ("burst", "all") and t - self.last_burst >= 0.1:
            self.last_burst = t
            end = time.perf_counter() + 0.01
            for _ in range(1000):
                self.seq += 1
                p = (
                    self.rng.uniform(0, 300),
                    self.rng.uniform(-263, 263),
                    self.rng.uniform(-148, 148),
                    self.rng.uniform(-30, 30),
                    0.0,
                    0.0,
                )
                self.send(self.pose(self.seq, round(t, 6), p), True)
            self.burst_overrun = max(getattr(self, "burst_overrun", 0.0), time.perf_counter() - end)


def foot(port, seq, action, key):
    body = json.dumps(
        {"v": 1, "type": "footswitch", "seq": seq, "source": "pedal", "action": action}
    ).encode()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(seal(key, "footswitch", body) if key else body, ("127.0.0.1", port))


def second_differences(robot, t_of):
    """Per cycle k >= 2 of where the robot stood: (t, |Δ² xyz| norm, max |Δ² abc|, late).

    ``late``: the robot missed a reply in cycle k - 2, k - 1 or k, so it held one cycle on
    its own (RSI does) and a velocity change of up to one step is the late reply's, not the
    cell's: the service's next reply stays within one step of every correction the robot
    may hold then (the last reply or the one before), which can hold it a second cycle.
    """
    pos, late_at = robot.positions, robot.late_at
    out = []
    for k in range(2, len(pos)):
        a, b, c = pos[k - 2], pos[k - 1], pos[k]
        if not all(map(math.isfinite, a + b + c)):
            continue
        d2 = [c[i] - 2 * b[i] + a[i] for i in range(6)]
        late = late_at[k] != late_at[max(0, k - 3)]
        out.append((t_of(k), math.sqrt(sum(x * x for x in d2[:3])), max(map(abs, d2[3:])), late))
    return out


def window_rows(robot, camera_start_k):
    def t_of(k):
        return (k - camera_start_k) * 0.004

    d2 = second_differences(robot, t_of)
    windows = {
        "before": (0.0, TRACK[0]),
        "tracking-hostile": TRACK,
        "lost": (LOST[0], LOST[1] + 0.05),
        "rejoin-hostile": BLEND,
        "after-rejoin": (BLEND[1], HOLD_AT),
        "hold-release-hostile": HOLD,
        "after": (HOLD[1], END),
    }
    rows = {}
    for name, (a, b) in windows.items():
        sel = [x for x in d2 if a <= x[0] < b]
        on_time = [x for x in sel if not x[3]]
        ys = [v[1] for k, _i, _t, v in robot.replies if a <= t_of(k) < b]
        rows[name] = {
            "cycles": len(sel),
            "late_adjacent": len(sel) - len(on_time),
            "max_d2_xyz_mm": round(max((x[1] for x in on_time), default=0.0), 4),
            "max_d2_abc_deg": round(max((x[2] for x in on_time), default=0.0), 4),
            "over_acc": sum(x[1] > ACC_XYZ + TOL or x[2] > ACC_ABC + TOL for x in on_time),
            "max_d2_xyz_late_mm": round(max((x[1] for x in sel), default=0.0), 4),
            "y_range": [round(min(ys), 2), round(max(ys), 2)] if ys else None,
        }
    return rows


def note_late(_k, robot):
    """Every cycle: the robot's late count so far (its replies that missed their cycle)."""
    robot.late_at.append(robot.late)


def main() -> int:
    mode = sys.argv[1] if len(sys.argv) > 1 else "all"
    key = KEY if "keyed" in sys.argv[2:] else None
    env = {"TELEWELD_KEY": KEY.hex()} if key else None
    with serve(env=env) as s:
        robot = Robot(s.rsi, int((END + 1.0) / 0.004), hook=note_late)
        robot.late_at = []
        camera = Camera(s.pose, mode, key)
        robot.start()
        time.sleep(0.3)
        k_cam = robot.k
        camera.start()
        t0 = time.perf_counter()
        time.sleep(max(0.0, HOLD_AT - (time.perf_counter() - t0)))
        foot(s.footswitch, time.time_ns() // 1000, "hold", key)
        time.sleep(max(0.0, RELEASE_AT - (time.perf_counter() - t0)))
        foot(s.footswitch, time.time_ns() // 1000, "press", key)
        camera.join()
        robot.join()
        rss = s.rss_kb()
    sm = s.summary or {}
    check = check_replies(robot.replies)
    print(
        json.dumps(
            {
                "mode": mode,
                "keyed": key is not None,
                "camera_sent": camera.sent,
                "burst_overrun_s": round(getattr(camera, "burst_overrun", 0.0), 4),
                "robot_cycles": robot.cycles,
                "robot_late": robot.late,
                "bad_replies": len(robot.bad_replies),
                "check": check,
                "motion": check_motion(robot),
                "windows": window_rows(robot, k_cam),
                "service": brief(sm),
                "pose_malformed_reasons": sm.get("pose", {}).get("malformed_reasons"),
                "filter": sm.get("pose", {}).get("filter"),
                "limited": sm.get("limited"),
                "service_rss_kb": rss,
                "events": [e.get("message") for e in sm.get("events", [])][:14],
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
