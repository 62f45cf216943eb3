"""``teleweld serve`` restarted (same ports) under a running keyless ``teleweld gui``.

.venv/bin/python benchmarks/attack_live/gui_restart.py

The GUI starts against the first serve; the operator's HOLD goes over its page channel.
That serve stops and a new one starts on the same ports (so the same page socket path);
the operator's HOLD and press then go to the new one. Printed: each serve's page-channel
counts, the GUI's ``footswitch_via_page``, and whether the new serve's HOLD latched (a
plain press forged from another socket refused as a release, the page's press taken).
"""

from __future__ import annotations

import json
import socket
import sys
import time

from gui_peer import post, token, via_page
from live import Robot, footswitch, free_ports, gui, serve, show


def main() -> int:
    out = {}
    ports = free_ports(4)
    (http,) = free_ports(1)
    with serve(ports=ports) as first:
        g = gui(first, http)
        tok = token(http)
        robot = Robot(first.rsi, 10**6, until=2.0)
        robot.start()
        time.sleep(0.3)
        out["hold_1"] = post(http, "hold", tok)
        time.sleep(0.5)
        robot.join()
    out["first_page"] = first.summary["footswitch"]["page"]
    try:
        with serve(ports=ports) as second:
            robot = Robot(second.rsi, 10**6, until=4.0)
            robot.start()
            time.sleep(0.3)
            out["hold_2"] = post(http, "hold", tok)
            time.sleep(0.5)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a forged press
                forged = footswitch(time.time_ns() // 1000, "gui")
                s.sendto(forged, ("127.0.0.1", second.footswitch))
            time.sleep(0.5)
            out["press_2"] = post(http, "footswitch", tok)
            time.sleep(0.5)
            out["via_page"] = via_page(http, tok)
            robot.join()
    finally:
        g.terminate()
        g.wait(10)
    fs = second.summary["footswitch"]
    out["second_page"] = fs["page"]
    out["second_releases_refused"] = fs.get("releases_refused")
    out["second_states"] = [
        e["message"][:70] for e in second.summary.get("events", []) if e.get("kind") == "state"
    ][:6]
    return show(json.loads(json.dumps(out)))


if __name__ == "__main__":
    sys.exit(main())
