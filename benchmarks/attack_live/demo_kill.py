"""Kill one child of `teleweld demo --headless` (SIGKILL, by pid) mid-run.

Prints the demo's children before, its exit code and last lines, and any process of the
cell left alive afterwards (it should leave none).

    .venv/bin/python benchmarks/attack_live/demo_kill.py [robot-sim|serve|pose-sim|fit] [AFTER_S]
        [joints|pose]   (the demo's --robot: the simulator drives the KR 6 R900's joints, or
                         is the bare stand-in; default joints)
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import time

from live import BIN


def tree(pid: int) -> list[tuple[int, str]]:
    out = subprocess.run(
        ["ps", "-o", "pid=,args=", "--ppid", str(pid)], capture_output=True, text=True
    ).stdout
    found = []
    for line in out.splitlines():
        child, _, args = line.strip().partition(" ")
        found.append((int(child), args))
        found += tree(int(child))
    return found


def udp_of(pids: list[int]) -> dict[int, list[tuple[str, str]]]:
    """(local, peer) UDP sockets of each pid, from ss."""
    out = subprocess.run(["ss", "-uapn"], capture_output=True, text=True).stdout
    found: dict[int, list[tuple[str, str]]] = {p: [] for p in pids}
    for line in out.splitlines()[1:]:
        cols = line.split()
        for p in pids:
            if f"pid={p}," in line:
                found[p].append((cols[3], cols[4]))
    return found


def pick(which: str, pids: list[int]) -> int | None:
    """The child by its sockets: serve binds 3+, robot-sim is connected to serve's first."""
    socks = udp_of(pids)
    serve = max(pids, key=lambda p: len(socks[p]), default=None)
    if which == "serve":
        return serve
    mine = {local.rsplit(":", 1)[1] for local, _peer in socks.get(serve, [])}
    connected = [
        p
        for p in pids
        if p != serve and any(peer.rsplit(":", 1)[1] in mine for _l, peer in socks[p])
    ]
    if which == "robot-sim":
        return connected[0] if connected else None
    others = [p for p in pids if p != serve and p not in connected and socks[p]]
    return others[0] if others else None


def main() -> int:
    which = sys.argv[1] if len(sys.argv) > 1 else "robot-sim"
    after = float(sys.argv[2]) if len(sys.argv) > 2 else 10.0
    robot = sys.argv[3] if len(sys.argv) > 3 else "joints"
    outdir = tempfile.mkdtemp(prefix="attack-demo-")
    log = open(f"{outdir}/demo.txt", "w")  # a file: orphans holding a pipe would hang us
    demo = subprocess.Popen(
        [
            str(BIN),
            "demo",
            "--headless",
            "--duration",
            "40",
            "--robot",
            robot,
            "--output-dir",
            outdir,
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    time.sleep(after)
    children = tree(demo.pid)
    victim = pick(which, [p for p, _a in children])
    if victim is not None:
        os.kill(victim, signal.SIGKILL)
    try:
        demo.wait(timeout=120)
    except subprocess.TimeoutExpired:
        demo.kill()
        demo.wait()
    time.sleep(5.0)
    out = open(f"{outdir}/demo.txt").read()
    alive = [(p, a) for p, a in children if p != victim and os.path.exists(f"/proc/{p}")]
    alive = [(p, a) for p, a in alive if open(f"/proc/{p}/stat").read().split()[2] != "Z"]
    print(
        json.dumps(
            {
                "killed": which,
                "robot": robot,
                "victim": victim,
                "children": [a[:120] for _p, a in children],
                "exit": demo.returncode,
                "last_lines": out.strip().splitlines()[-8:],
                "left_alive": alive,
            },
            indent=1,
        )
    )
    for p, _a in alive:  # clean up what the demo left (only its own children)
        os.kill(p, signal.SIGKILL)
    return 0


if __name__ == "__main__":
    sys.exit(main())
