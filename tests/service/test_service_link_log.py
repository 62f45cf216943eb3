"""The robot link's alarms and counters are in the service's session log, and replay brings
them back: read from the real MCAP file the service wrote.

The test plays the robot in lockstep (the standard library's XML, not teleweld's formatter):
a packet at least 4 ms after the last, then its reply, so every packet is one cell cycle.
Its ``<Delay>`` stays 0 and then rises by one per packet to the late limit (100); at one
cycle it reports its torch turned by 25 deg; a stranger sends packets of its own, and the
robot's address also sends an oversized datagram, an absurd pose (1e308) and junk. Truths:
what the test sent -- the Delay of each cycle's packet, the glitch's cycle, the stranger's
and the hostile datagrams' counts.
"""

from __future__ import annotations

import socket
import time
import xml.etree.ElementTree as ET

import numpy as np
from service_harness import serving

from teleweld.service import parse_config
from teleweld.session import recorded_settings, replay_session
from teleweld.sessionlog import export_csv, read_session

START = (445.0, 0.0, 900.0, 180.0, 0.0, 180.0)
N = 400
GLITCH = 150  # the packet (0-based) whose RIst reports the torch turned by 25 deg in A
RISE = N - 101  # Delay 0 up to here, then +1 per packet: 100 (the late limit) at the last
STRANGER = 12  # its packets, sent between cycles 20 and 31
HOSTILE_AT = {60: b"<Rob>" + b"x" * 6000 + b"</Rob>", 70: None, 80: b"\x00\xffjunk"}


def delay(k: int) -> int:
    return max(0, k - RISE)


def rob(ipoc: int, pose, d: int) -> bytes:
    root = ET.Element("Rob", {"Type": "KUKA"})
    attrs = {a: repr(float(v)) for a, v in zip("XYZABC", pose, strict=True)}
    ET.SubElement(root, "RIst", attrs)
    ET.SubElement(root, "RSol", attrs)
    ET.SubElement(root, "Delay", {"D": str(d)})
    ET.SubElement(root, "IPOC").text = str(ipoc)
    return ET.tostring(root)


def play(service) -> None:
    address = service.addresses["rsi"]
    robot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    robot.settimeout(5.0)
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    next_send = time.perf_counter()
    try:
        for k in range(N):
            # paced like a robot (4 ms): a packet early on the clock is no cycle of its own
            # (it is answered with the held correction), so after a late packet (a loaded
            # machine) the next is still 4 ms after it, never sent early to catch up
            time.sleep(max(0.0, next_send - time.perf_counter()))
            next_send = time.perf_counter() + 0.004
            ipoc = 1000 + 4 * k
            if k in HOSTILE_AT:  # queued just before the robot's good packet
                robot.sendto(HOSTILE_AT[k] or rob(ipoc - 2, (1e308, *START[1:]), delay(k)), address)
            if 20 <= k < 20 + STRANGER:
                stranger.sendto(rob(5000 + 4 * k, START, 0), address)
            pose = (*START[:3], START[3] - 25.0, *START[4:]) if k == GLITCH else START
            robot.sendto(rob(ipoc, pose, delay(k)), address)
            while int(ET.fromstring(robot.recv(65536)).find("IPOC").text) != ipoc:
                pass  # a hold for a bad packet of its own address: not this cycle's reply
    finally:
        robot.close()
        stranger.close()


def config(path):
    return parse_config(
        {
            "link": {"rsi_port": 0, "pose_port": 0, "footswitch_port": 0, "telemetry": False},
            "rsi": {"handshake_packets": 1},
            "controller": {"fit_worker": "thread"},
            "log": {"path": str(path)},
        },
        source="test",
    )


def held(log, field: str) -> list:
    """A link field per logged cycle: each record holds from its cycle until the next one."""
    records, j, value, out = sorted(log.link, key=lambda r: r.cycle), 0, None, []
    for number in log.cycles.cycle:
        while j < len(records) and records[j].cycle <= number:
            value, j = getattr(records[j], field), j + 1
        out.append(value)
    return out


def test_link_alarms_and_counters_are_logged_and_replayed(tmp_path):
    path = tmp_path / "session.mcap"
    with serving(config(path)) as (service, result):
        play(service)
    summary = result["summary"]
    assert summary.cycles == N and summary.superseded == 0  # one cycle per packet
    log = read_session(path)
    assert log.cycles.t.size == N and log.counts["/teleweld/robot/link"] == len(log.link)
    # the robot's late count of every cycle, as it sent it in <Delay>
    assert held(log, "late") == [delay(k) for k in range(N)]
    assert all(s == 1 for s in held(log, "session"))
    # the glitch: a robot-pose condition at its cycle only, naming the orientation
    pose_cycles = [
        int(n)
        for n, alarms in zip(log.cycles.cycle, held(log, "alarms"), strict=True)
        if any(kind == "robot-pose" for kind, _ in alarms)
    ]
    assert pose_cycles == [int(log.cycles.cycle[GLITCH])]
    message = next(m for r in log.link for k, m in r.alarms if k == "robot-pose")
    assert "its orientation is 25.0 deg from" in message
    kinds = {a.kind for a in log.alarms}
    assert {"robot-pose", "foreign-packets", "late-limit"} <= kinds
    # the lock's event at the first cycle
    assert log.link[0].cycle == log.cycles.cycle[0] and log.link[0].events[0][0] == "robot"
    # every counter of the link in the last /diagnostics
    link = next(s for s in log.diagnostics[-1].statuses if s.name == "teleweld: robot link")
    assert link.values["foreign"] == str(STRANGER)
    assert link.values["malformed oversize"] == "1" and link.values["malformed encoding"] == "1"
    assert link.values["malformed bad-value"] == "1" and link.values["sessions"] == "0"

    # export: link.csv, one row per record
    export_csv(log, tmp_path / "csv")
    rows = (tmp_path / "csv" / "link.csv").read_text(encoding="utf-8").splitlines()[2:]
    assert len(rows) == len(log.link) and any(
        "robot-pose: " in r and "its orientation is 25.0 deg" in r for r in rows
    )

    # replay: the link's inputs are fed back, so its alarms come back at their cycles
    replayed = tmp_path / "replay.mcap"
    replay_session(log, recorded_settings(log), replayed)
    again = read_session(replayed)
    assert held(again, "late") == held(log, "late")
    assert held(again, "alarms") == held(log, "alarms")
    link_kinds = {"robot-pose", "foreign-packets", "late-limit"}
    first = {k: min(a.t for a in log.alarms if a.kind == k) for k in link_kinds}
    again_first = {k: min(a.t for a in again.alarms if a.kind == k) for k in link_kinds}
    np.testing.assert_allclose(list(again_first.values()), list(first.values()), atol=1e-9)
