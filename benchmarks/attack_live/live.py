"""A stranger's harness for attacking a *running* ``teleweld serve`` (a subprocess).

Nothing of teleweld is imported: the robot here is the standard library's XML and a UDP
socket, the service is the installed ``teleweld`` command started the way a user starts it.
Each attack script under ``benchmarks/attack_live/`` builds on :func:`serve`,
:class:`Robot` and :func:`check_replies` (or, during a weld with extrapolation, on
:func:`weld`, :class:`TimedRobot` and :class:`Spoofer`) and prints plain numbers.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

BIN = Path(sys.executable).parent / "teleweld"
AXES = "XYZABC"
JOINTS = tuple(f"A{i}" for i in range(1, 7))
STEP = (1.0, 1.0, 1.0, 0.5, 0.5, 0.5)  # serve's default correction_step
TOTAL = (300.0, 300.0, 300.0, 15.0, 15.0, 15.0)  # and correction_total


def free_ports(n: int) -> list[int]:
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


class Served:
    """A running ``teleweld serve``: ports, process, and after stop() its summary."""

    def __init__(self, proc, ports, workdir):
        self.proc, self.workdir = proc, Path(workdir)
        self.rsi, self.pose, self.footswitch, self.telemetry = ports
        self.summary: dict | None = None
        self.stderr = ""
        self.rss: list[int] = []  # resident memory (kB) at the marks :func:`weld` takes

    def rss_kb(self) -> int:
        return rss_kb(self.proc.pid)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(2)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.stderr = (self.workdir / "stderr.txt").read_text()
        path = self.workdir / "summary.json"
        if path.exists():
            self.summary = json.loads(path.read_text())


def write_config(workdir, ports, extra_toml: str = "", link: str = "") -> Path:
    """``workdir``/cell.toml: a ``[link]`` table of the four ``ports`` (RSI, pose, footswitch,
    telemetry) and the keys in ``link``, then ``extra_toml``."""
    rsi, pose, fs, tel = ports
    cfg = Path(workdir) / "cell.toml"
    cfg.write_text(
        f"[link]\nrsi_port = {rsi}\npose_port = {pose}\nfootswitch_port = {fs}\n"
        f"telemetry_port = {tel}\n" + link + extra_toml
    )
    return cfg


def check_config(extra_toml: str = "", *, link: str = "", ports=None):
    """``teleweld serve --check`` of the configuration :func:`serve` would start with."""
    workdir = tempfile.mkdtemp(prefix="attack-live-")
    cfg = write_config(workdir, ports or free_ports(4), extra_toml, link)
    return subprocess.run(
        [str(BIN), "serve", "--check", "--config", str(cfg)], capture_output=True, text=True
    )


@contextlib.contextmanager
def serve(extra_toml: str = "", *, link: str = "", env: dict | None = None, ports=None, keep=None):
    """Start ``teleweld serve`` on free loopback ports with ``extra_toml`` appended (and
    the keys in ``link`` added to its ``[link]`` table)."""
    rsi, pose, fs, tel = ports or free_ports(4)
    workdir = keep or tempfile.mkdtemp(prefix="attack-live-")
    cfg = write_config(workdir, (rsi, pose, fs, tel), extra_toml, link)
    err = open(Path(workdir) / "stderr.txt", "w")
    proc = subprocess.Popen(
        [str(BIN), "serve", "--config", str(cfg), "--summary-json", f"{workdir}/summary.json"],
        stdout=open(Path(workdir) / "stdout.txt", "w"),
        stderr=err,
        env={**os.environ, **(env or {})},
    )
    served = Served(proc, (rsi, pose, fs, tel), workdir)
    deadline = time.time() + 60
    while "serving:" not in (Path(workdir) / "stderr.txt").read_text():
        if proc.poll() is not None or time.time() > deadline:
            raise RuntimeError("serve did not start: " + (Path(workdir) / "stderr.txt").read_text())
        time.sleep(0.1)
    try:
        yield served
    finally:
        served.stop()


def pose_sim(served: Served, duration: float, *, env=None, presses=()) -> subprocess.Popen:
    args = [str(BIN), "pose-sim", "--port", str(served.pose), "--footswitch-port"]
    args += [str(served.footswitch), "--duration", str(duration)]
    for p in presses:
        args += ["--press", str(p)]
    return subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, **(env or {})},
    )


def rss_kb(pid: int) -> int:
    """Resident memory of process ``pid`` (kB, from /proc; -1 if it has none, a zombie)."""
    with open(f"/proc/{pid}/status") as f:
        return next((int(x.split()[1]) for x in f if x.startswith("VmRSS")), -1)


def gui(served: Served, http_port: int, *, token: str | None = None, env=None) -> subprocess.Popen:
    """``teleweld gui`` on ``http_port`` for a running serve (its stderr in the workdir)."""
    args = [str(BIN), "gui", "--port", str(http_port), "--telemetry-port", str(served.telemetry)]
    args += ["--footswitch-port", str(served.footswitch), "--pose-port", str(served.pose)]
    if token is not None:
        args += ["--token", token]
    return subprocess.Popen(
        args,
        stdout=subprocess.DEVNULL,
        stderr=open(f"{served.workdir}/gui.txt", "w"),
        env={**os.environ, **(env or {})},
    )


def fmt(v: float) -> str:
    return f"{v:.4f}" if isinstance(v, float) and math.isfinite(v) else str(v)


def rob(ipoc, pose, *, delay=0, joints=None, tag_case=None) -> bytes:
    """A ``<Rob>`` packet in the ROS-I / KUKA example layout."""
    root = ET.Element("Rob", {"Type": "KUKA"})
    attrs = {a: fmt(v) for a, v in zip(AXES, pose, strict=True)}
    ET.SubElement(root, tag_case or "RIst", attrs)
    ET.SubElement(root, "RSol", attrs)
    if joints is not None:
        ET.SubElement(root, "AIPos", {a: fmt(v) for a, v in zip(JOINTS, joints, strict=True)})
    ET.SubElement(root, "Delay", {"D": str(delay)})
    ET.SubElement(root, "IPOC").text = str(ipoc)
    return ET.tostring(root)


def parse_reply(data: bytes):
    """(ipoc, 'RKorr'|'AK', 6 floats) of a ``<Sen>`` reply; raises on anything odd."""
    root = ET.fromstring(data)
    for tag, names in (("RKorr", AXES), ("AK", JOINTS)):
        el = root.find(tag)
        if el is not None:
            return int(root.find("IPOC").text), tag, [float(el.get(n)) for n in names]
    raise ValueError(f"no correction in {data[:200]!r}")


class Robot(threading.Thread):
    """A 4 ms absolute-RKorr robot standing at origin + last applied correction.

    ``hook(k, robot)`` may return bytes to send instead of the normal packet in cycle k,
    or ``False`` to send nothing. The robot records every reply (cycle, ipoc, values),
    every position it stood at and when (``times``, s from its start, one per entry of
    ``positions``), and the cycles before which the reply to its previous packet had not
    come (``late_cycles``). It applies only the reply to the packet it last sent, read just
    before the next packet goes out, and stops after ``cycles`` packets or ``until`` s of
    its schedule, whichever comes first.
    """

    def __init__(
        self,
        port,
        cycles,
        *,
        origin=(445.0, 0.0, 890.0, 180.0, 0.0, 180.0),
        joints=None,
        hook=None,
        period=0.004,
        bind_port=0,
        catch_up=True,
        until=math.inf,
    ):
        super().__init__(daemon=True)
        self.address = ("127.0.0.1", port)
        self.cycles, self.period, self.hook, self.until = cycles, period, hook, until
        self.catch_up, self.t0_shift = catch_up, 0.0
        self.origin = list(origin)
        self.joints = None if joints is None else list(joints)
        self.applied = [0.0] * 6
        self.ipoc, self.delay, self.k = 1000, 0, 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", bind_port))
        self.sock.setblocking(False)
        self.replies: list[tuple[int, int, str, list[float]]] = []
        self.bad_replies: list[bytes] = []
        self.late = 0
        self.late_cycles: set[int] = set()
        self.positions: list[list[float]] = []  # where it stood, every cycle
        self.times: list[float] = []  # when it sent from there (s from its start)

    @property
    def clock(self) -> float:
        """When its last packet went out (s from its start; 0 before the first)."""
        return self.times[-1] if self.times else 0.0

    def position(self):
        base = self.origin if self.joints is None else self.joints
        return [b + a for b, a in zip(base, self.applied, strict=True)]

    def packet(self) -> bytes:
        if self.joints is None:
            return rob(self.ipoc, self.position(), delay=self.delay)
        return rob(self.ipoc, self.origin, delay=self.delay, joints=self.position())

    def interval(self, k: int) -> float:
        """The time (s) from packet k - 1's due time to packet k's: one period (0 for the
        first); time lost in a stall given as ``t0_shift`` is skipped, not caught up."""
        shift, self.t0_shift = self.t0_shift, 0.0
        return (self.period if k else 0.0) + shift

    def run(self) -> None:
        t0 = time.perf_counter()
        due, waiting = t0, None
        for k in range(self.cycles):
            self.k = k
            due += self.interval(k)
            if due - t0 > self.until:
                break
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            elif not self.catch_up and wait < -self.period:
                due -= wait  # too far behind: from now on, not back to back
            got = self.collect(waiting)
            if waiting is not None and got is None:
                self.delay += 1
                self.late += 1
                self.late_cycles.add(k)
            elif got is not None:
                self.applied = got
            data = self.hook(k, self) if self.hook else None
            self.positions.append(self.position())
            self.times.append(time.perf_counter() - t0)
            if data is False:
                waiting = None
                continue
            self.sock.sendto(data if data is not None else self.packet(), self.address)
            waiting = self.ipoc
            self.ipoc += 4
        time.sleep(0.02)
        self.collect(None)
        self.sock.close()

    def collect(self, waiting):
        found = None
        while True:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, ConnectionRefusedError):
                return found
            try:
                ipoc, tag, values = parse_reply(data)
            except Exception:
                self.bad_replies.append(data)
                continue
            self.replies.append((self.k, ipoc, tag, values))
            if ipoc == waiting:
                found = values


def check_replies(replies, step=STEP, total=TOTAL, tol=1.5e-4) -> dict:
    """Worst step and total of a robot's received corrections, and whether they break limits."""
    worst_step, worst_total, nonfinite, breaks = [0.0] * 6, [0.0] * 6, 0, []
    prev = None
    for k, ipoc, _tag, values in replies:
        if not all(math.isfinite(v) for v in values):
            nonfinite += 1
            continue
        for i, v in enumerate(values):
            worst_total[i] = max(worst_total[i], abs(v))
            if abs(v) > total[i] + tol:
                breaks.append((k, ipoc, "total", i, v))
            if prev is not None:
                d = abs(v - prev[i])
                worst_step[i] = max(worst_step[i], d)
                if d > step[i] + tol:
                    breaks.append((k, ipoc, "step", i, d))
        prev = values
    return {
        "replies": len(replies),
        "nonfinite": nonfinite,
        "worst_step": [round(v, 4) for v in worst_step],
        "worst_total": [round(v, 4) for v in worst_total],
        "breaks": breaks[:10],
        "n_breaks": len(breaks),
    }


def brief(summary: dict | None) -> dict:
    """The service summary's counters an attack report needs."""
    if summary is None:
        return {"summary": None}
    keys = (
        "packets",
        "cycles",
        "replies",
        "held",
        "late",
        "own_late",
        "malformed",
        "malformed_reasons",
        "ipoc_gaps",
        "stop_reason",
    )
    out = {k: summary.get(k) for k in keys}
    robot = summary.get("robot", {})
    out["robot"] = {k: robot.get(k) for k in ("robot", "sessions", "foreign_total", "handshake")}
    for port in ("pose", "footswitch"):
        s = summary.get(port, {})
        out[port] = {
            k: s.get(k)
            for k in ("received", "refused", "refused_reasons", "budget_exhausted", "malformed")
        }
    out["alarms"] = sorted({a["kind"] for a in summary.get("alarms", [])})
    out["compute_p99_us"] = summary.get("compute", {}).get("p99_us")
    out["reply_p99_us"] = summary.get("reply_latency", {}).get("p99_us")
    return out


class Hand(threading.Thread):
    """A keyless 50 Hz pose source: y = amplitude sin(2 pi t / period) mm in the box."""

    def __init__(
        self, port, duration, amplitude=60.0, period=1.5, seal=None, source="camera", turn_deg=0.0
    ):
        super().__init__(daemon=True)
        self.address, self.duration = ("127.0.0.1", port), duration
        self.amplitude, self.period, self.seal, self.source = amplitude, period, seal, source
        self.turn = turn_deg
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sent: list[bytes] = []
        self.seq0 = time.time_ns() // 1000

    def run(self) -> None:
        t0 = time.perf_counter()
        n = 0
        while (t := time.perf_counter() - t0) < self.duration:
            y = self.amplitude * math.sin(2 * math.pi * t / self.period)
            turn = round(self.turn * math.sin(2 * math.pi * t / (2 * self.period)), 4)
            body = json.dumps(
                {
                    "v": 1,
                    "type": "pose",
                    "source": self.source,
                    "seq": self.seq0 + n,
                    "t": round(t, 6),
                    "pose": [150.0, round(y, 4), 0.0, turn, turn, turn],
                },
                separators=(",", ":"),
            ).encode()
            data = self.seal(body) if self.seal else body
            self.sent.append(data)
            self.sock.sendto(data, self.address)
            n += 1
            time.sleep(max(0.0, t0 + n * 0.02 - time.perf_counter()))
        self.sock.close()


def seal(key: bytes, role: str, body: bytes) -> bytes:
    """docs/security.md's framing, written from the spec (hmac, not teleweld)."""
    import hashlib
    import hmac

    tag = hmac.new(key, b"teleweld-mac-v1\x00" + role.encode() + b"\x00" + body, hashlib.sha256)
    return body + tag.digest()


def y_travel(replies, k0, k1) -> float:
    """Sum of |change of RKorr Y| between cycles k0 and k1 (how much the robot followed)."""
    ys = [v[1] for k, _i, _t, v in replies if k0 <= k < k1]
    return sum(abs(b - a) for a, b in itertools.pairwise(ys))


def check_motion(robot, step=STEP) -> dict:
    """Largest per-cycle move of the robot itself (where it stood), per axis."""
    worst, where = [0.0] * 6, [None] * 6
    for k in range(1, len(robot.positions)):
        a, b = robot.positions[k - 1], robot.positions[k]
        for i in range(6):
            d = abs(b[i] - a[i])
            if d > worst[i]:
                worst[i], where[i] = d, k
    over = [i for i in range(6) if worst[i] > step[i] + 1.5e-4]
    return {"worst_move": [round(v, 4) for v in worst], "at_cycle": where, "beyond_step_axes": over}


def report(robot, summary: dict | None, fields: dict) -> int:
    """Print a script's ``fields`` and the common checks as one JSON object; 0 (its exit status).

    The checks: :func:`check_replies` of the robot's replies, :func:`check_motion` of its
    motion and the :func:`brief` of the service's summary, after ``fields``.
    """
    checks = {
        "check": check_replies(robot.replies),
        "motion": check_motion(robot),
        "service": brief(summary),
    }
    return show({**fields, **checks})


def show(fields: dict) -> int:
    """Print ``fields`` as one JSON object; 0 (a script's exit status)."""
    print(json.dumps(fields, indent=1))
    return 0


class TimedRobot(Robot):
    """A :class:`Robot` that sends on a schedule: ``gap(k, robot)`` is the time (s) from
    packet k - 1's due time (from its start, for k = 0) to packet k's (0: back to back)."""

    def __init__(self, port, cycles, gap, *, until=math.inf, **kwargs):
        super().__init__(port, cycles, until=until, **kwargs)
        self.gap = gap

    def interval(self, k: int) -> float:
        return self.gap(k, self)


def four_ms(k: int, robot: Robot) -> float:
    """A :class:`TimedRobot` ``gap``: 4 ms before every packet (the first one's too)."""
    return 0.004


def weld(end_s: float, presses, *, attackers=None, gap=four_ms, **robot_kwargs):
    """An attack during a weld with extrapolation: ``teleweld serve``, ``teleweld pose-sim``
    welding for ``end_s`` + 1 s and pressing the footswitch at ``presses`` (s), a
    :class:`TimedRobot` (``gap``, ``robot_kwargs``) on the RSI port for ``end_s`` s, and
    the threads ``attackers(served, robot)`` returns, started just after the robot.

    Returns the stopped service (its ``rss``: resident kB before the robot started and after
    it stopped), the robot and the attackers' threads.
    """
    with serve() as s:
        ps = pose_sim(s, end_s + 1, presses=presses)
        robot = TimedRobot(s.rsi, 10**6, gap, until=end_s, **robot_kwargs)
        threads = tuple(attackers(s, robot)) if attackers else ()
        s.rss.append(s.rss_kb())
        robot.start()
        for t in threads:
            t.start()
        robot.join()
        s.rss.append(s.rss_kb())
        ps.wait(30)
    return s, robot, threads


class Spoofer(threading.Thread):
    """A forger with the robot's own address: ``after`` s after each packet the robot sends
    from ``start_s`` to ``stop_s`` of its clock, ``make(n, robot)`` (n: 0, 1, ...) goes out
    from the robot's very socket, so the service sees the robot's address and port.
    ``sent``: how many went out.
    """

    def __init__(self, robot: Robot, make, start_s: float, stop_s: float, after: float):
        super().__init__(daemon=True)
        self.robot, self.make, self.after = robot, make, after
        self.start_s, self.stop_s = start_s, stop_s
        self.sent = 0

    def run(self) -> None:
        r, seen, n = self.robot, -1, 0
        while r.is_alive():
            if len(r.times) == seen or not self.start_s <= r.clock < self.stop_s:
                time.sleep(0.0005)
                continue
            seen = len(r.times)
            time.sleep(self.after)
            data, n = self.make(n, r), n + 1
            try:
                r.sock.sendto(data, r.address)
            except OSError:  # the robot closed its socket: it is done
                continue
            self.sent += 1


def footswitch(seq: int, source: str, action: str = "press") -> bytes:
    """A keyless footswitch datagram (``action`` "press" or "hold")."""
    body = {"v": 1, "type": "footswitch", "seq": seq, "source": source, "action": action}
    return json.dumps(body).encode()


def state_changes(summary: dict | None, n: int = 8) -> list[str]:
    """The first ``n`` state changes in a service summary's events (messages, 90 characters)."""
    events = (summary or {}).get("events", [])
    return [e["message"][:90] for e in events if e.get("kind") == "state"][:n]


def robot_figures(robot: Robot, windows=(0.1,)) -> dict:
    """A timed robot's own figures: packets sent, late replies, replies not finite or not
    parsed, and its fastest speeds (:func:`speeds`) over each of ``windows`` (s)."""
    out = {
        "packets_sent": len(robot.times),
        "robot_late": robot.late,
        "nonfinite_or_bad_replies": nonfinite_replies(robot),
    }
    for w in windows:
        out[f"speed_{w:g}s"] = speeds(robot.times, robot.positions, w)
    return out


def speeds(times, positions, window=0.1) -> dict:
    """Fastest translation of a robot over any ``window`` s of its own clock (mm/s).

    ``path``: the length of the path it moved (sum of its per-packet moves) over the window;
    ``net``: the distance between where it stood at the window's two ends. Both are held
    to serve's motion limit (250 mm/s by default). Also its largest move between two
    packets (translation norm) and the time between them.
    """
    steps = [0.0] + [math.dist(a[:3], b[:3]) for a, b in itertools.pairwise(positions)]
    cum = list(itertools.accumulate(steps))
    best_path = best_net = 0.0
    where = None
    j = 0
    for i in range(len(times)):
        while times[i] - times[j] > window:
            j += 1
        span = times[i] - times[j]
        if span < 0.5 * window:
            continue
        path = (cum[i] - cum[j]) / span
        net = math.dist(positions[i][:3], positions[j][:3]) / span
        if path > best_path:
            best_path, where = path, round(times[j], 3)
        best_net = max(best_net, net)
    big = max(range(len(steps)), key=steps.__getitem__, default=0)
    return {
        "window_s": window,
        "max_step_norm_mm": round(steps[big], 4) if steps else 0.0,
        "its_interval_ms": round((times[big] - times[big - 1]) * 1e3, 2) if big else None,
        "max_path_mm_s": round(best_path, 1),
        "max_net_mm_s": round(best_net, 1),
        "at_s": where,
    }


def nonfinite_replies(robot) -> int:
    """Replies whose correction holds a NaN or an infinity, or that did not parse."""
    bad = sum(not all(math.isfinite(v) for v in values) for *_x, values in robot.replies)
    return bad + len(robot.bad_replies)
