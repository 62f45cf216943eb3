"""A flood of datagrams forged with the service's address at ``teleweld robot-sim``.

.venv/bin/python benchmarks/attack_live/robot_sim_flood.py [PRIORITY]

``teleweld robot-sim`` (``--realtime-priority PRIORITY``, 0: none) runs 6 s against a live
``teleweld serve``. From 2 s to 4 s after it bound its socket, a raw socket (root) sends
UDP datagrams to the simulator's port with the service's own address and port as their
source (what a forger on the RSI network can do; on loopback only root can), each a
60-byte non-RSI body, as fast as Python sends. The simulator's socket is connected to
the service, so the kernel hands it these. Printed: how many were sent, the simulator's
summary lines, the service's packets and replies (did the simulator keep its 4 ms
clock?), and the CPU time the simulator used.
"""

from __future__ import annotations

import os
import socket
import struct
import subprocess
import sys
import time

from live import BIN, serve, show


def checksum(data: bytes) -> int:
    if len(data) % 2:
        data += b"\0"
    total = sum(struct.unpack(f"!{len(data) // 2}H", data))
    while total >> 16:
        total = (total & 0xFFFF) + (total >> 16)
    return ~total & 0xFFFF


def forged_udp(src_port: int, dst_port: int, body: bytes) -> bytes:
    length = 8 + len(body)
    ip = struct.pack("!BBHHHBBH4s4s", 0x45, 0, 20 + length, 0, 0, 64, 17, 0,
                     bytes([127, 0, 0, 1]), bytes([127, 0, 0, 1]))  # fmt: skip
    return ip + struct.pack("!HHHH", src_port, dst_port, length, 0) + body


def sim_port(pid: int, rsi_port: int) -> int | None:
    """The simulator's local UDP port: the socket in /proc/net/udp connected to the RSI port."""
    with open("/proc/net/udp") as f:
        next(f)
        for line in f:
            fields = line.split()
            local, remote = fields[1], fields[2]
            if remote.endswith(f":{rsi_port:04X}") and remote != "00000000:0000":
                return int(local.split(":")[1], 16)
    return None


def main() -> int:
    priority = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    out = {"priority": priority}
    with serve() as s:
        args = [str(BIN), "robot-sim", "--host", "127.0.0.1", "--port", str(s.rsi)]
        args += ["--duration", "6"]
        if priority:
            args += ["--realtime-priority", str(priority)]
        sim = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        port, deadline = None, time.monotonic() + 30
        while port is None and time.monotonic() < deadline:  # its start (imports) is slow
            time.sleep(0.05)
            port = sim_port(sim.pid, s.rsi)
        time.sleep(2.0)
        out["sim_port"] = port
        raw = socket.socket(socket.AF_INET, socket.SOCK_RAW, socket.IPPROTO_RAW)
        packet = forged_udp(s.rsi, port or 9, b"x" * 60)
        sent, stop = 0, time.monotonic() + 2.0
        while time.monotonic() < stop:
            try:
                raw.sendto(packet, ("127.0.0.1", 0))
                sent += 1
            except OSError:
                pass
        out["forged_sent"] = sent
        try:
            text, _ = sim.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            sim.kill()
            text, _ = sim.communicate()
            out["sim_hung"] = True
        out["sim_rc"] = sim.returncode
        out["sim_output"] = [x[:110] for x in text.strip().splitlines()[-8:]]
        t = os.times()
        out["children_cpu_s"] = round(t.children_user + t.children_system, 2)
    sm = s.summary or {}
    out["service_packets"] = sm.get("packets")
    out["service_replies"] = sm.get("replies")
    out["service_late"] = sm.get("late")
    return show(out)


if __name__ == "__main__":
    sys.exit(main())
