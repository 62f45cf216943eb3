"""Attacks on the page channel (the Unix datagram socket ``teleweld serve`` binds for the page).

.venv/bin/python benchmarks/attack_live/page_channel.py [two|garbage|foreign]

* ``two``: a second serve (other ports) started with the same ``page_socket`` path while
  the first runs; then the second stops. Which serve gets the page's HOLD at each stage,
  and does the path still lead to a live serve?
* ``garbage``: absurd datagrams on the socket (empty, NUL, non-UTF-8, deep JSON, 64 KiB,
  a valid hold padded past the service's read size), then one genuine HOLD: counted how?
* ``foreign``: a child as uid 65534 tries to reach the socket (connect and send).
"""

from __future__ import annotations

import json
import os
import socket
import sys
import tempfile
import time
from pathlib import Path

from live import Robot, footswitch, serve, show


def send(path: str, data: bytes) -> str:
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as s:
        try:
            s.sendto(data, path)
        except OSError as exc:
            return type(exc).__name__
    return "sent"


def page(summary) -> dict:
    return (summary or {}).get("footswitch", {}).get("page", {})


def two() -> int:
    d = Path(tempfile.mkdtemp(prefix="page-two-"))
    path = str(d / "page.sock")
    link = f'page_socket = "{path}"\n'
    out = {}
    with serve(link=link) as a:
        ra = Robot(a.rsi, 4000)
        ra.start()
        time.sleep(0.5)
        out["a_alone"] = send(path, footswitch(1, "gui", "hold"))
        try:
            with serve(link=link) as b:
                rb = Robot(b.rsi, 500)
                rb.start()
                time.sleep(0.5)
                out["with_b"] = send(path, footswitch(2, "gui", "hold"))
                time.sleep(0.5)
        except RuntimeError as exc:
            out["b_refused"] = str(exc).strip().splitlines()[-1][:200]
            b = None
        time.sleep(0.3)
        out["after_b_stopped"] = send(path, footswitch(3, "gui", "hold"))
        out["path_exists_after_b"] = os.path.exists(path)
        time.sleep(0.3)
        ra.until = 0
        ra.join()
    out["a_holds"] = page(a.summary).get("holds")
    out["b_holds"] = page(b.summary).get("holds") if b else None
    return show(out)


def garbage() -> int:
    d = Path(tempfile.mkdtemp(prefix="page-garbage-"))
    path = str(d / "page.sock")
    deep = b"[" * 100_000 + b"]" * 100_000
    valid = footswitch(7, "gui", "hold")
    padded = valid[:-1] + b"," + b'"pad": "' + b"x" * 8000 + b'"}'
    big = b"{" + b" " * 60_000 + b"}"
    cases = {
        "empty": b"",
        "nul": b"\0" * 100,
        "latin1": b"\xff\xfe" * 50,
        "deep": deep[:200_000],
        "big": big,
        "padded_hold": padded,
        "nan": b'{"v":1,"type":"footswitch","seq":NaN,"source":"gui","action":"hold"}',
        "huge_seq": json.dumps(
            {"v": 1, "type": "footswitch", "seq": 10**400, "source": "gui", "action": "hold"}
        ).encode(),
    }
    out = {}
    with serve(link=f'page_socket = "{path}"\n') as s:
        robot = Robot(s.rsi, 1000)
        robot.start()
        time.sleep(0.3)
        for name, data in cases.items():
            out[name] = send(path, data)
            time.sleep(0.05)
        out["genuine"] = send(path, footswitch(8, "gui", "hold"))
        time.sleep(0.3)
        out["alive"] = s.proc.poll() is None
        out["rss_kb"] = s.rss_kb()
        robot.join()
    out["page"] = page(s.summary)
    return show(out)


def foreign() -> int:
    out = {}
    with serve() as s:
        robot = Robot(s.rsi, 500)
        robot.start()
        path = next(Path(tempfile.gettempdir()).glob(f"teleweld-*/page-{s.footswitch}.sock"))
        out["path"] = str(path)
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            os.setgid(65534)
            os.setuid(65534)
            os.write(w, send(str(path), footswitch(1, "gui", "hold")).encode())
            os._exit(0)
        os.close(w)
        os.waitpid(pid, 0)
        out["as_65534"] = os.read(r, 100).decode()
        out["direct_root"] = send(str(path), footswitch(2, "gui", "hold"))
        robot.join()
    out["page"] = page(s.summary)
    return show(out)


if __name__ == "__main__":
    mode = sys.argv[1] if len(sys.argv) > 1 else "two"
    sys.exit({"two": two, "garbage": garbage, "foreign": foreign}[mode]())
