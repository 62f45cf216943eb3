"""Input-side attacks of issue 12 against ``teleweld serve``'s loop, over real loopback.

Each attack runs a fresh :class:`teleweld.service.Service` in a thread, an independent robot
client (the robot simulator's ``<Rob>`` formatter and reply parser) that sends one packet
every 4 ms and records every reply, a camera that sends a constant pose at 50 Hz, and the
attacker. It prints one line per attack; run it against another tree (e.g. the code before
authentication) with ``PYTHONPATH=<tree>/src``::

    python benchmarks/attack_inputs.py
    git worktree add /tmp/base-a2 745a911
    PYTHONPATH=/tmp/base-a2/src python benchmarks/attack_inputs.py

Where the tree has no sealing (``teleweld.wire.seal_pose`` missing), the camera and the
presses are sent unsealed, which is all that tree can take; the attacker is the same.
"""

from __future__ import annotations

import json
import math
import socket
import subprocess
import sys
import threading
import time

import numpy as np

import teleweld.wire as wire
from teleweld.robot import DEFAULT_START_POSE, RobotSimulator, parse_sen_reply
from teleweld.security import seal
from teleweld.service import Service, parse_config

KEY = bytes(range(32))
SEALS = hasattr(wire, "seal_pose")
CAMERA_POSE = (150.0, 0.0, 0.0, 0.0, 15.0, 0.0)
AXES = ("X", "Y", "Z", "A", "B", "C")
STEP_MM = 1.0


def _config(telemetry_port: int | None, key: bool) -> object:
    link: dict = {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0}
    if telemetry_port is None:
        link["telemetry"] = False
    else:
        link["telemetry_port"] = telemetry_port
    table: dict = {
        "link": link,
        "extrapolation": {"fit_window_s": 2.0},
        "controller": {"fit_worker": "thread"},
        "rsi": {"correction_step": [STEP_MM] * 3 + [0.1] * 3},
    }
    if key:
        table["auth"] = {"key": KEY.hex()}
    return parse_config(table, source="attack")


def _pose(seq: int, t: float, pose, source: str = "camera", key: bytes | None = KEY) -> bytes:
    body = wire.encode_pose(seq, t, pose, source)
    return seal(key, "pose", body) if (SEALS and key is not None) else body


def _press(seq: int, source: str = "pedal", key: bytes | None = KEY) -> bytes:
    body = wire.encode_footswitch(seq, source)
    return seal(key, "footswitch", body) if (SEALS and key is not None) else body


class Run:
    """One service, a paced robot client recording every reply, a camera and hooks."""

    def __init__(self, *, key: bool = True, telemetry: bool = False) -> None:
        self.tele = None
        port = None
        if telemetry:
            self.tele = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.tele.bind(("127.0.0.1", 0))
            self.tele.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
            self.tele.settimeout(0.5)
            port = self.tele.getsockname()[1]
        self.service = Service(_config(port, key))
        self.summary = None
        ready = threading.Event()

        def run() -> None:
            self.summary = self.service.run(on_ready=lambda _: ready.set())

        self.thread = threading.Thread(target=run, daemon=True)
        self.thread.start()
        if not ready.wait(120):
            raise RuntimeError("service did not start")
        self.rsi = self.service.addresses["rsi"]
        self.pose_addr = self.service.addresses["pose"]
        self.foot_addr = self.service.addresses["footswitch"]
        self.robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.robot.settimeout(0.2)
        self.formatter = RobotSimulator(port=self.rsi[1])
        self.cam = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.corrections: list[np.ndarray] = []
        self.missing = 0
        self.camera_sent = 0
        self.seq0 = time.time_ns() // 1000

    def cycles(self, n: int, hook=None, camera: bool = True) -> None:
        start = time.monotonic()
        base = len(self.corrections) + self.missing
        for i in range(n):
            k = base + i
            wait = start + 0.004 * i - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            if camera and k % 5 == 0:
                self.cam.sendto(_pose(self.seq0 + k, 0.004 * k, CAMERA_POSE), self.pose_addr)
                self.camera_sent += 1
            if hook is not None:
                hook(k)
            self.robot.sendto(self.formatter.rob_packet(4 * k, DEFAULT_START_POSE, 0), self.rsi)
            try:
                reply = parse_sen_reply(self.robot.recv(65536))
            except (TimeoutError, OSError):
                self.missing += 1
                continue
            self.corrections.append(np.array([float(reply.values[f"RKorr.{a}"]) for a in AXES]))

    def finish(self) -> dict:
        alive = self.thread.is_alive()
        self.service.stop()
        self.thread.join(30)
        self.service.close()
        c = np.array(self.corrections) if self.corrections else np.zeros((1, 6))
        steps = np.abs(np.diff(c, axis=0)) if len(c) > 1 else np.zeros((1, 6))
        out = {
            "alive": alive,
            "replies": len(self.corrections),
            "missing": self.missing,
            "finite": bool(np.all(np.isfinite(c))),
            "max_abs_y": float(np.nanmax(np.abs(c[:, 1]))),
            "max_step_mm": float(np.nanmax(steps[:, :3])),
            "summary": self.summary,
        }
        if self.tele is not None:
            bad = total = 0
            try:
                while True:
                    data = self.tele.recv(65536)
                    total += 1
                    try:
                        json.loads(data, parse_constant=_refuse)
                    except ValueError:
                        bad += 1
            except (TimeoutError, OSError):
                pass
            out["telemetry"], out["telemetry_bad"] = total, bad
        for sock in (self.robot, self.cam, self.tele):
            if sock is not None:
                sock.close()
        return out


def _refuse(name: str) -> None:
    raise ValueError(f"not JSON: {name}")


def attack_huge_integer() -> str:
    run = Run(key=False)
    run.cycles(50)
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    big = "9" * 400
    for text in (
        '{"v":1,"type":"pose","seq":1,"t":' + big + ',"pose":[150,0,0,0,15,0]}',
        '{"v":1,"type":"pose","seq":1,"t":1.0,"pose":[' + big + ",0,0,0,15,0]}",
    ):
        atk.sendto(text.encode(), run.pose_addr)
    run.cycles(200)
    r = run.finish()
    return f"alive={r['alive']} replies={r['replies']}/250 missing={r['missing']}"


def attack_absurd(values=(1e4, 1e6, 1e12, 1e30)) -> str:
    run = Run(key=True)
    run.cycles(600)  # tracking, then extrapolating? no: the camera holds the pose
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    seqs = iter(range(10**6))

    def hook(k: int) -> None:
        if k % 50 == 3:
            y = values[(k // 50) % len(values)]
            pose = (150.0, y, 0.0, 0.0, 15.0, 0.0)
            atk.sendto(
                _pose(run.seq0 + 10**9 + next(seqs), 0.004 * k, pose, "tracker"), run.pose_addr
            )

    run.cycles(600, hook)
    r = run.finish()
    return (
        f"max|RKorr.Y| {r['max_abs_y']:.3f} mm, max step {r['max_step_mm']:.3f} mm "
        f"(limit {STEP_MM:g}), alive={r['alive']}"
    )


def attack_1e308() -> str:
    run = Run(key=True, telemetry=True)
    run.cycles(300)
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for i, v in enumerate((1e308, -1e308, 1.7e308)):
        pose = (v, v, v, 0.0, 15.0, 0.0)
        atk.sendto(_pose(run.seq0 + 10**9 + i, 1.2, pose, "tracker"), run.pose_addr)
    run.cycles(300)
    r = run.finish()
    return (
        f"RKorr finite={r['finite']}, telemetry not JSON {r['telemetry_bad']}/{r['telemetry']}, "
        f"alive={r['alive']}"
    )


def attack_forged_pose() -> str:
    run = Run(key=True)
    run.cycles(300)
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    wrong = bytes(32)

    def hook(k: int) -> None:  # another local process, 50 Hz, ramps y to +60 mm in 4 s
        if k % 5 == 0:
            y = min(60.0, 60.0 * (k - 300) / 1000.0)
            pose = (150.0, y, 0.0, 0.0, 15.0, 0.0)
            atk.sendto(_pose(k, 0.004 * k, pose, "camera", key=None), run.pose_addr)
            atk.sendto(_pose(run.seq0 + 10**9 + k, 0.004 * k, pose, "camera", wrong), run.pose_addr)

    run.cycles(1500, hook, camera=False)  # the camera has gone quiet; the forger takes over
    r = run.finish()
    return f"max|RKorr.Y| {r['max_abs_y']:.3f} mm (forger ramps to +60 mm)"


def attack_forged_press() -> str:
    run = Run(key=True)
    run.cycles(300)
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for i in range(5):
        atk.sendto(_press(run.seq0 + i, "pedal", key=None), run.foot_addr)
        atk.sendto(_press(run.seq0 + 100 + i, "pedal", bytes(32)), run.foot_addr)
    run.cycles(50)
    r = run.finish()
    return f"forged presses taken {r['summary'].footswitch['presses']}/10"


def attack_replay() -> str:
    run = Run(key=True)
    run.cycles(200)
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    press = _press(run.seq0, "pedal")
    atk.sendto(press, run.foot_addr)
    run.cycles(100)
    old = _pose(run.seq0 + 10**9, 0.4, (150.0, 40.0, 0.0, 0.0, 15.0, 0.0), "camera")
    for _ in range(20):  # a captured press and a captured pose, replayed
        atk.sendto(press, run.foot_addr)
    run.cycles(300, lambda k: atk.sendto(old, run.pose_addr) if k % 5 == 1 else None)
    others = [_press(run.seq0 + 1, f"panel-{n}") for n in range(40)]

    def panels(k: int) -> None:  # 40 other sources, one press each, 4 per 40 ms
        if k % 10 == 0 and others:
            for _ in range(4):
                if others:
                    atk.sendto(others.pop(), run.foot_addr)

    run.cycles(120, panels)
    atk.sendto(press, run.foot_addr)  # the captured press once more
    run.cycles(50)
    r = run.finish()
    taken = r["summary"].footswitch["presses"]
    panel = r["summary"].footswitch.get("admitted_from", {})
    panel_presses = sum(v for k, v in panel.items() if k.startswith("panel-")) if panel else 40
    return (
        f"captured press taken {taken - panel_presses} times (1 original, 20 replays, 1 more "
        f"after 40 other sources); "
        f"max|RKorr.Y| {r['max_abs_y']:.3f} mm (replayed pose at +40 mm, 1 original)"
    )


FLOODER = r"""
import os, socket, sys, time
host, pose, foot, seconds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
rate = float(sys.argv[5])  # datagrams per second and port; 0: as fast as it can
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
junk = os.urandom(200)
forged = b'{"v":1,"type":"footswitch","seq":1,"source":"pedal"}' + os.urandom(32)
start = time.monotonic()
end = start + seconds
n = 0
while time.monotonic() < end:
    if rate and n / 2 > rate * (time.monotonic() - start):
        time.sleep(0.001)
        continue
    for _ in range(100):
        try:
            s.sendto(junk, (host, pose)); s.sendto(forged, (host, foot)); n += 2
        except OSError:
            pass
print(n)
"""


def attack_flood(rate: float = 0.0) -> str:
    run = Run(key=True)
    run.cycles(100)
    presses = {250, 500, 750, 1000, 1250}
    seqs = iter(range(run.seq0, run.seq0 + 100))
    flood = subprocess.Popen(
        [sys.executable, "-c", FLOODER, "127.0.0.1", str(run.pose_addr[1]),
         str(run.foot_addr[1]), "7", str(rate)],
        stdout=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    time.sleep(0.5)
    sent_before = run.camera_sent
    atk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def hook(k: int) -> None:
        if (k - 100) in presses:
            atk.sendto(_press(next(seqs), "pedal"), run.foot_addr)

    run.cycles(1500, hook)
    flood.wait(30)
    flooded = int(flood.stdout.read().strip() or 0)
    r = run.finish()
    summary = r["summary"]
    camera = run.camera_sent - sent_before
    taken = summary.pose.get("admitted_from", {}).get("camera", summary.pose["accepted"])
    return (
        f"presses {summary.footswitch['presses']}/5, camera frames taken {taken} of "
        f"{run.camera_sent} sent ({camera} during the flood; filter used "
        f"{summary.pose['accepted']}), flood {flooded / 7:.0f} datagrams/s, "
        f"replies {r['replies']}/1600, late {summary.late}"
    )


def attack_exposed() -> str:
    try:
        parse_config({"link": {"pose_host": "0.0.0.0"}, "auth": {"key_env": ""}})
    except ValueError as exc:
        return f"refused: {str(exc)[:70]}"
    return "accepted"


ATTACKS = {
    "400-digit integer in pose/t": attack_huge_integer,
    "absurd finite y (1e4..1e30 mm)": attack_absurd,
    "1e308 frame": attack_1e308,
    "forged pose (no key / wrong key)": attack_forged_pose,
    "forged footswitch": attack_forged_press,
    "replayed press and pose": attack_replay,
    "flood on pose + footswitch ports (20k/s each)": lambda: attack_flood(20000.0),
    "flood on pose + footswitch ports (flat out)": attack_flood,
    "pose_host 0.0.0.0 without key": attack_exposed,
}


def main() -> None:
    import logging

    logging.disable(logging.WARNING)
    only = sys.argv[1:]
    print(f"tree: {wire.__file__}  sealing: {SEALS}")
    for name, attack in ATTACKS.items():
        if only and not any(o in name for o in only):
            continue
        try:
            result = attack()
        except Exception as exc:  # a tree that cannot run the attack at all
            result = f"error: {type(exc).__name__}: {exc}"
        print(f"| {name} | {result} |", flush=True)
    _ = math


if __name__ == "__main__":
    main()
