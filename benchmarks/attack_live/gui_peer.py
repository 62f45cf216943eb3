"""Another user's request to a keyless ``teleweld gui`` trying to pass as the operator's own.

.venv/bin/python benchmarks/attack_live/gui_peer.py

The GUI server sends a request's press over the service's page channel (authenticated:
it releases the page's HOLD) only when the kernel's table of loopback sockets says the
client runs as the GUI's own user. Here, after the page's HOLD (as the operator, root), a
child running as uid 65534 fetches the page token (``GET /``) and presses
``POST /api/footswitch`` in three ways: plainly; with ``X-Forwarded-For: 127.0.0.1:<the
GUI's own port>`` (the GUI server's end of the child's own connection is a socket of the
GUI's user with that local address); and with ``X-Forwarded-For`` naming the local port
of an operator's connection kept open to the GUI. Counted: the GUI's ``footswitch_via_page``
after each, and the service's page presses and refused releases. Needs root (setuid).
"""

from __future__ import annotations

import http.client
import json
import os
import re
import socket
import sys
import time

from live import Robot, free_ports, gui, serve, show


def request(port, method, path, body=None, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    conn.request(method, path, body=body, headers=headers or {})
    resp = conn.getresponse()
    data = resp.read()
    conn.close()
    return resp.status, data


def token(port) -> str:
    for _ in range(200):
        try:
            _, page = request(port, "GET", "/")
            return re.search(rb'name="teleweld-token" content="([^"]+)"', page).group(1).decode()
        except OSError:
            time.sleep(0.1)
    raise RuntimeError("no GUI")


def post(port, what, tok, forwarded=None) -> int:
    headers = {"Content-Type": "application/json", "X-Teleweld-Token": tok}
    if forwarded:
        headers["X-Forwarded-For"] = forwarded
    return request(port, "POST", f"/api/{what}", b"{}", headers)[0]


def via_page(port, tok) -> int:
    _, body = request(port, "GET", "/api/status", headers={"X-Teleweld-Token": tok})
    return json.loads(body).get("footswitch_via_page", -1)


def as_nobody(port, forwarded) -> int:
    """POST /api/footswitch as uid 65534 (a forked child); its HTTP status."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            os.setgid(65534)
            os.setuid(65534)
            status = post(port, "footswitch", token(port), forwarded)
        except Exception as exc:  # reported to the parent
            os.write(w, repr(exc).encode())
            os._exit(1)
        os.write(w, str(status).encode())
        os._exit(0)
    os.close(w)
    os.waitpid(pid, 0)
    out = os.read(r, 1000).decode()
    os.close(r)
    return int(out) if out.isdigit() else out


def main() -> int:
    out = {}
    (http,) = free_ports(1)
    with serve() as s:
        robot = Robot(s.rsi, 5000)
        robot.start()
        g = gui(s, http)
        try:
            tok = token(http)
            keep = socket.create_connection(("127.0.0.1", http))  # the operator's connection
            operator_port = keep.getsockname()[1]
            out["operator_hold"] = post(http, "hold", tok)
            time.sleep(0.5)  # the three copies
            out["via_page_after_hold"] = via_page(http, tok)
            for name, fwd in (
                ("plain", None),
                ("xff_gui_port", f"127.0.0.1:{http}"),
                ("xff_operator_port", f"127.0.0.1:{operator_port}"),
            ):
                out[f"nobody_{name}"] = as_nobody(http, fwd)
                time.sleep(0.5)
                out[f"via_page_after_{name}"] = via_page(http, tok)
            keep.close()
            time.sleep(0.3)
        finally:
            g.terminate()
            g.wait(10)
            robot.until = 0
            robot.join()
    fs = s.summary["footswitch"]
    out["service_page"] = fs.get("page")
    out["releases_refused"] = fs.get("releases_refused")
    return show(out)


if __name__ == "__main__":
    sys.exit(main())
