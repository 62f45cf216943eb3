"""Every port flooded at once for FLOOD_S seconds: RSI, pose, footswitch, telemetry, websocket.

A keyed `teleweld serve` and `teleweld gui` (token), a sealed 50 Hz camera and a 4 ms
robot. Phases: ``quiet`` (5 s), ``cpu`` (5 s: one busy process per flooder, sending
nothing -- the CPU share a flood takes, without its packets), ``flood`` (FLOOD_S: four
flooder processes, one per UDP port, as fast as Python sends, rotating their source
socket every 200 datagrams so no per-address shunning settles it, plus websockets from
the page's origin with the token sending junk frames), ``after`` (5 s quiet).

Per phase: cycles, replies the robot got in time (its own cycle) and its late count, the
RKorr Y travel (is the robot still following the hand), the RSS of serve and gui. At the
end the service's late/own_late counts and the refusal counters of every port.

    .venv/bin/python benchmarks/attack_live/flood_all.py [FLOOD_S [PORTS]]
    (default 20 s, PORTS rsi,pose,footswitch,telemetry,ws: a comma list floods only those)
"""

from __future__ import annotations

import asyncio
import json
import multiprocessing
import os
import re
import socket
import sys
import time

import httpx
import websockets
from live import (
    Hand,
    Robot,
    brief,
    check_motion,
    check_replies,
    free_ports,
    gui,
    rss_kb,
    seal,
    serve,
    y_travel,
)

KEY = bytes(range(32))


def busy(stop) -> None:
    while not stop.is_set():
        sum(range(1000))


def flooder(role: str, port: int, stop) -> None:
    """Send ``role``'s hostile datagrams to ``port`` until ``stop``; rotate the socket."""
    n, sock = 0, None
    rob_tpl = (
        '<Rob Type="KUKA"><RIst X="1" Y="2" Z="3" A="0" B="0" C="0"/>'
        '<Delay D="0"/><IPOC>%d</IPOC></Rob>'
    )
    while not stop.is_set():
        if n % 200 == 0:
            if sock is not None:
                sock.close()
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind(("127.0.0.1", 0))
        k = n % 4
        if role == "rsi":
            data = (rob_tpl % (n * 4)).encode() if k < 2 else os.urandom(64 + n % 1400)
        elif role == "pose":
            body = json.dumps(
                {
                    "v": 1,
                    "type": "pose",
                    "source": f"cam{n % 50}",
                    "seq": n,
                    "t": n * 0.02,
                    "pose": [280, 250, 140, 0, 0, 0],
                }
            ).encode()
            data = (body, body + bytes(32), os.urandom(100), b"{" * 2000)[k]
        elif role == "footswitch":
            body = json.dumps(
                {"v": 1, "type": "footswitch", "seq": n, "source": f"p{n % 50}", "action": "hold"}
            ).encode()
            data = (body, body + bytes(32), os.urandom(80), b"[]")[k]
        else:  # telemetry, to the GUI's port
            body = {
                "v": 1,
                "type": "telemetry",
                "cycle": n,
                "t": n * 0.004,
                "state": "extrapolating",
                "phase": "running",
                "hand": [1e300] * 6,
                "command": [0] * 6,
                "margin_mm": -5,
                "near_edge": True,
            }
            data = (json.dumps(body).encode(), os.urandom(200), b"null", b"\xff" * 3000)[k]
        try:
            sock.sendto(data, ("127.0.0.1", port))
        except OSError:
            pass
        n += 1
    sock.close()


async def ws_flood(url: str, origin: str, token: str, seconds: float) -> dict:
    frames, opened, refused = 0, 0, 0
    end = time.perf_counter() + seconds
    junk = [
        "not json",
        "{}",
        '{"type":"nope"}',
        '{"type":"pen","u":1e308,"v":-1e308,"t":1}',
        "[" * 5000,
        "x" * 60000,
    ]

    async def one() -> None:
        nonlocal frames, opened, refused
        while time.perf_counter() < end:
            try:
                async with websockets.connect(
                    f"{url}?token={token}", origin=origin, open_timeout=5, max_queue=1
                ) as ws:
                    opened += 1
                    for i in range(500):
                        await ws.send(junk[i % len(junk)])
                        frames += 1
                        if time.perf_counter() >= end:
                            break
            except Exception:
                refused += 1
                await asyncio.sleep(0.05)

    await asyncio.gather(*(one() for _ in range(4)))
    return {"frames": frames, "opened": opened, "closed_or_refused": refused}


def main() -> int:
    flood_s = float(sys.argv[1]) if len(sys.argv) > 1 else 20.0
    ports = (sys.argv[2] if len(sys.argv) > 2 else "rsi,pose,footswitch,telemetry,ws").split(",")
    env = {"TELEWELD_KEY": KEY.hex()}
    http = free_ports(1)[0]
    token = "attack-live-token-0123456789"
    rows, ws_out = [], {}
    with serve(env=env) as s:
        gui_proc = gui(s, http, token=token, env=env)
        base = f"http://127.0.0.1:{http}"
        for _ in range(100):
            try:
                page = httpx.get(f"{base}/?token={token}", timeout=1).text
                break
            except httpx.HTTPError:
                time.sleep(0.2)
        token = re.search(r'name="teleweld-token" content="([^"]+)"', page).group(1)
        total = 15.0 + flood_s
        hand = Hand(s.pose, total + 2, seal=lambda b: seal(KEY, "pose", b))
        robot = Robot(s.rsi, int((total + 1) / 0.004))
        hand.start()
        robot.start()
        time.sleep(1.0)
        ctx = multiprocessing.get_context("fork")
        for name, seconds in (("quiet", 4.0), ("cpu", 5.0), ("flood", flood_s), ("after", 5.0)):
            k0, late0 = robot.k, robot.late
            rss0 = (s.rss_kb(), rss_kb(gui_proc.pid))
            stop = ctx.Event()
            procs = []
            if name == "cpu":
                procs = [ctx.Process(target=busy, args=(stop,)) for _ in range(4)]
            elif name == "flood":
                procs = [  # a port not flooded: its process only burns the CPU
                    ctx.Process(target=flooder, args=(role, port, stop))
                    if role in ports
                    else ctx.Process(target=busy, args=(stop,))
                    for role, port in (
                        ("rsi", s.rsi),
                        ("pose", s.pose),
                        ("footswitch", s.footswitch),
                        ("telemetry", s.telemetry),
                    )
                ]
            for p in procs:
                p.start()
            if name == "flood" and "ws" in ports:
                url = f"ws://127.0.0.1:{http}/ws"
                ws_out = asyncio.run(ws_flood(url, base, token, seconds))
            else:
                time.sleep(seconds)
            stop.set()
            for p in procs:
                p.join(5)
            k1 = robot.k
            replied = len({k for k, *_ in robot.replies if k0 <= k < k1})
            rows.append(
                {
                    "phase": name,
                    "cycles": k1 - k0,
                    "replied_cycles": replied,
                    "robot_late": robot.late - late0,
                    "y_travel_mm": round(y_travel(robot.replies, k0, k1), 1),
                    "serve_rss_kb": [rss0[0], s.rss_kb()],
                    "gui_rss_kb": [rss0[1], rss_kb(gui_proc.pid)],
                }
            )
        gui_alive = gui_proc.poll() is None
        try:
            status = httpx.get(
                f"{base}/api/status", headers={"X-Teleweld-Token": token}, timeout=5
            ).status_code
        except httpx.HTTPError as exc:
            status = repr(exc)
        robot.join()
        gui_proc.terminate()
        gui_proc.wait(10)
    sm = s.summary or {}
    print(
        json.dumps(
            {
                "flood_s": flood_s,
                "ports": ports,
                "phases": rows,
                "websocket": ws_out,
                "gui_alive_after": gui_alive,
                "gui_status_after": status,
                "check": check_replies(robot.replies),
                "motion": check_motion(robot),
                "service": brief(sm),
                "superseded": sm.get("superseded"),
                "foreign_total": sm.get("robot", {}).get("foreign_total"),
                "alarms": sorted({a["kind"] for a in sm.get("alarms", [])}),
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
