"""The operator page of a running cell (`teleweld serve` + `teleweld gui`), as a stranger.

Requests without the page token, with another Origin or Host, a form POST, websockets
from another origin, then -- with the token a plain GET hands out on a keyless loopback
cell -- a websocket that floods presses and pen messages with absurd times, slow
websockets that never read, and a large POST body. Prints the status code of each and
the service's and GUI's counters.

    .venv/bin/python benchmarks/attack_live/gui_attacks.py
"""

from __future__ import annotations

import asyncio
import json
import re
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
    serve,
)


async def ws_try(url, origin, token):
    q = f"?token={token}" if token else ""
    try:
        async with websockets.connect(url + q, origin=origin, open_timeout=5) as ws:
            await asyncio.wait_for(ws.recv(), 3)
            return "open"
    except websockets.exceptions.InvalidStatus as exc:
        return f"refused {exc.response.status_code}"
    except websockets.exceptions.ConnectionClosed as exc:
        return f"closed {exc.rcvd.code if exc.rcvd else None}"


async def ws_flood(url, origin, token, n):
    async with websockets.connect(f"{url}?token={token}", origin=origin) as ws:
        await ws.recv()
        for _i in range(n):
            await ws.send('{"type":"footswitch"}')
        await ws.send(json.dumps({"type": "source", "source": "pen"}))
        for _i, t in enumerate([0.0, 1e9, -1e9, 1e308, 5.0, 4.0, 4.0, 3.0]):
            await ws.send(json.dumps({"type": "pen", "u": 0.5, "v": 0.5, "t": t}))
        await ws.send('{"type":"pen","u":NaN,"v":Infinity,"t":0}')
        await ws.send(json.dumps({"type": "source", "source": "camera"}))
        await asyncio.sleep(0.5)


async def slow(url, origin, token, n, seconds):
    conns = [
        await websockets.connect(f"{url}?token={token}", origin=origin, max_queue=1)
        for _ in range(n)
    ]
    # never read: the server's sends pile up in TCP buffers / its queues
    await asyncio.sleep(seconds)
    for c in conns:
        c.transport.abort()


def main() -> int:
    http_port = free_ports(1)[0]
    out: dict = {}
    with serve() as s:
        gui_proc = gui(s, http_port)
        base, wsurl, origin = (
            f"http://127.0.0.1:{http_port}",
            f"ws://127.0.0.1:{http_port}/ws",
            f"http://127.0.0.1:{http_port}",
        )
        for _ in range(100):
            try:
                httpx.get(base + "/", timeout=1)
                break
            except httpx.HTTPError:
                time.sleep(0.2)
        hand = Hand(s.pose, 40.0)
        robot = Robot(s.rsi, 9000)
        hand.start()
        robot.start()
        c = httpx.Client(timeout=10)
        out["evil_host"] = c.get(base + "/", headers={"Host": "evil.example"}).status_code
        page = c.get(base + "/").text
        token = re.search(r'name="teleweld-token" content="([^"]+)"', page).group(1)
        j = {"Content-Type": "application/json"}
        post = base + "/api/footswitch"
        out["post_no_token"] = c.post(post, headers=j, content="{}").status_code
        out["post_evil_origin"] = c.post(
            post,
            headers={**j, "X-Teleweld-Token": token, "Origin": "http://evil.example"},
            content="{}",
        ).status_code
        out["post_null_origin"] = c.post(
            post, headers={**j, "X-Teleweld-Token": token, "Origin": "null"}, content="{}"
        ).status_code
        out["post_form"] = c.post(
            post, headers={"X-Teleweld-Token": token, "Content-Type": "text/plain"}, content="x"
        ).status_code
        out["post_ok_no_origin"] = c.post(
            base + "/api/hold", headers={**j, "X-Teleweld-Token": token}, content="{}"
        ).status_code
        out["post_huge"] = c.post(
            base + "/api/alarms/ack",
            headers={**j, "X-Teleweld-Token": token},
            content=b'{"kind": "' + b"a" * 50_000_000 + b'"}',
        ).status_code
        out["gui_rss_after_huge_kb"] = rss_kb(gui_proc.pid)
        out["ws_evil_origin"] = asyncio.run(ws_try(wsurl, "http://evil.example", token))
        out["ws_no_token"] = asyncio.run(ws_try(wsurl, origin, None))
        out["ws_ok"] = asyncio.run(ws_try(wsurl, origin, token))
        presses0 = c.get(base + "/api/status", headers={**j, "X-Teleweld-Token": token}).json()
        asyncio.run(ws_flood(wsurl, origin, token, 2000))
        out["gui_status_after_flood"] = c.get(
            base + "/api/status", headers={**j, "X-Teleweld-Token": token}
        ).json()
        out["gui_status_before_flood_presses"] = presses0.get("footswitch_presses")
        r0 = rss_kb(gui_proc.pid)
        asyncio.run(slow(wsurl, origin, token, 50, 15.0))
        out["gui_rss_slow_ws_kb"] = [r0, rss_kb(gui_proc.pid)]
        robot.join()
        gui_proc.terminate()
        gui_proc.wait(10)
    sm = s.summary
    out["service"] = brief(sm)
    out["service_presses"] = sm["footswitch"].get("presses")
    out["service_pose_admitted_from"] = sm["pose"].get("admitted_from")
    out["service_filter"] = sm["pose"].get("filter")
    out["events"] = [e.get("message") for e in sm.get("events", [])][:12]
    out["check"], out["motion"] = check_replies(robot.replies), check_motion(robot)
    print(json.dumps(out, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
