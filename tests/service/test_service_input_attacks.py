"""Input-side attacks of issue 12 against the service loop, over real loopback sockets.

The service runs in a thread with a key; the test plays the robot (the robot simulator's
``<Rob>`` formatter and reply parser, one packet at a time, each reply recorded), a camera
that seals its frames with the cell's key, and the attackers. The truth of each test is
what the attacker sent by construction (how many forged, replayed, flooded datagrams) and
the robot's replies.
"""

import json
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from test_service_loop import correction, make_config, running

from teleweld.security import seal, unseal
from teleweld.wire import encode_footswitch, encode_pose, seal_footswitch, seal_pose

KEY = bytes(range(32))
HAND = (150.0, 0.0, 0.0, 0.0, 15.0, 0.0)


def keyed_config(**sections):
    return make_config(auth={"key": KEY.hex()}, **sections)


def test_forged_and_replayed_pose_never_reach_the_robot():
    """Another local process sends at +60 mm: unsealed, with a wrong key, and replays."""
    seq0 = time.time_ns() // 1000
    with running(keyed_config()) as (client, service, result):
        address = service.addresses["pose"]
        camera = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        forger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.exchange(0)
        replies, captured = [], None
        far = (150.0, 60.0, 0.0, 0.0, 15.0, 0.0)
        for k in range(1, 301):
            frame = seal_pose(KEY, seq0 + k, 0.004 * k, HAND, "camera")
            camera.sendto(frame, address)
            captured = captured or frame
            forger.sendto(encode_pose(k, 0.004 * k, far, "camera"), address)
            forger.sendto(seal_pose(bytes(32), seq0 + 10**6 + k, 0.004 * k, far, "camera"), address)
            forger.sendto(captured, address)  # a replay of the camera's first frame
            replies.append(correction(client.exchange(4 * k)))
            time.sleep(0.011)  # the camera at 90 Hz: within its rate limit (100/s)
        camera.close()
        forger.close()
    summary = result["summary"]
    pose = summary.pose
    assert pose["admitted_from"] == {"camera": 300}
    # every forged datagram refused: bad tags, the replays, and (once the forger's address
    # has failed 50 times in a second) unopened as a flood
    reasons = pose["refused_reasons"]
    assert set(reasons) <= {"bad-mac", "duplicate", "too-old", "flooding"}
    assert sum(reasons.values()) == pose["refused"] == 900
    assert reasons["bad-mac"] >= 50
    assert pose["accepted"] > 0  # the camera drove the filter
    assert np.max(np.abs(np.array(replies)[:, 1])) < 1.0  # never towards +60 mm


def test_footswitch_forgeries_replays_and_32_other_sources_press_nothing():
    seq0 = time.time_ns() // 1000
    with running(keyed_config()) as (client, service, result):
        address = service.addresses["footswitch"]
        pedal = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.exchange(0)
        press = seal_footswitch(KEY, seq0, "pedal")
        for _ in range(3):  # one press, repeated to survive loss
            pedal.sendto(press, address)
        pedal.sendto(encode_footswitch(seq0 + 1, "pedal"), address)  # unsealed
        pedal.sendto(seal(bytes(32), "footswitch", encode_footswitch(seq0 + 2, "pedal")), address)
        client.exchange(4)
        for n in range(40):  # 40 other (authenticated) sources fill the table
            pedal.sendto(seal_footswitch(KEY, seq0, f"panel-{n}"), address)
        client.exchange(8)
        for _ in range(3):  # the first press again: still a replay
            pedal.sendto(press, address)
        client.exchange(12)
        pedal.close()
    foot = result["summary"].footswitch
    # 1 + the 31 other sources that fit in the table of 32; nothing of the rest
    assert foot["presses"] == 32
    assert foot["admitted_from"]["pedal"] == 1
    assert foot["refused_reasons"]["duplicate"] == 2 + 3
    assert foot["refused_reasons"]["bad-mac"] == 2
    assert foot["refused_reasons"]["table-full"] == 9


def test_without_a_key_de_duplication_survives_32_other_sources():
    with running(make_config()) as (client, service, result):
        address = service.addresses["footswitch"]
        pedal = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.exchange(0)
        pedal.sendto(encode_footswitch(1, "gui"), address)
        client.exchange(4)
        for n in range(40):  # paced within the footswitch's limit (50/s, burst 10)
            pedal.sendto(encode_footswitch(1, f"panel-{n}"), address)
            if n % 2 == 1:
                time.sleep(0.15)
                client.exchange(8 + n)
        pedal.sendto(encode_footswitch(1, "gui"), address)  # a late repeat of press 1
        client.exchange(100)
        pedal.close()
    foot = result["summary"].footswitch
    assert foot["presses"] == 1 + 31  # the table never evicts "gui"
    assert foot["duplicates"] == 1
    assert foot["refused_reasons"]["table-full"] == 9


def test_a_backlog_of_stale_frames_is_dropped_at_start():
    seq0 = time.time_ns() // 1000
    with running(keyed_config()) as (client, service, result):
        camera = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for k in range(500):  # 10 s of camera frames queued before the robot came
            camera.sendto(
                seal_pose(KEY, seq0 + k, 0.02 * k, HAND, "camera"), service.addresses["pose"]
            )
        time.sleep(0.2)
        client.exchange(0)
        camera.close()
    pose = result["summary"].pose
    assert pose["stale"] == 500 and pose["accepted"] == 0


FLOODER = """
import socket, sys, time
pose, foot = int(sys.argv[1]), int(sys.argv[2])
rate, seconds = float(sys.argv[3]), float(sys.argv[4])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
junk = bytes(range(256)) * 2
start = time.monotonic()
n = 0
while time.monotonic() - start < seconds:
    if n > rate * (time.monotonic() - start):
        time.sleep(0.0005)
        continue
    for _ in range(10):
        s.sendto(junk, ("127.0.0.1", pose))
        s.sendto(junk, ("127.0.0.1", foot))
        n += 1
print(n, flush=True)
"""


@pytest.mark.slow
def test_a_flood_on_both_ports_starves_neither_the_camera_nor_the_presses():
    """10,000 junk datagrams/s on each port (the old loop read 16 presses per cycle)."""
    seq0 = time.time_ns() // 1000
    with running(keyed_config()) as (client, service, result):
        pose_address = service.addresses["pose"]
        foot_address = service.addresses["footswitch"]
        client.exchange(0)
        flood = subprocess.Popen(
            [sys.executable, "-c", FLOODER, str(pose_address[1]), str(foot_address[1]),
             "10000", "30"],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            camera = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            frames = presses = 0
            start = time.monotonic()
            for k in range(1, 1501):  # 6 s of a 4 ms robot, the camera at 50 Hz
                delay = start + 0.004 * k - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if k % 5 == 0:
                    camera.sendto(seal_pose(KEY, seq0 + k, 0.004 * k, HAND, "camera"), pose_address)
                    frames += 1
                if k % 300 == 150:  # a press the flood buries reaches the cell a cycle late:
                    # none at the last packet, which no cycle follows
                    camera.sendto(seal_footswitch(KEY, seq0 + k, "pedal"), foot_address)
                    presses += 1
                client.exchange(4 * k)
            camera.close()
        finally:
            flood.kill()
            flood.wait()
    summary = result["summary"]
    assert presses == 5 and summary.footswitch["presses"] == 5
    assert summary.pose["admitted_from"]["camera"] >= 0.99 * frames
    assert summary.pose["refused"] > 1000  # the flood did arrive, and was refused


def test_telemetry_stays_strict_json_and_counts_what_was_dropped_and_from_whom():
    """1e308, a 400-digit integer and absurd but finite frames (1e4..1e30 mm)."""
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    receiver.settimeout(1.0)
    seq0 = time.time_ns() // 1000
    step = 0.5
    config = keyed_config(
        telemetry_port=receiver.getsockname()[1],
        rsi={"correction_step": [step] * 3 + [0.1] * 3},
    )
    with running(config) as (client, service, result):
        address = service.addresses["pose"]
        camera = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.exchange(0)
        previous = correction(client.exchange(4))
        huge = '{"v":1,"type":"pose","source":"camera","seq":%d,"t":1' + "0" * 400 + "}"
        wild = [1e308, -1e308, 1e4, 1e6, 1e12, 1e30]
        for k in range(2, 402):
            t = 0.004 * k
            if k % 5 == 0:
                camera.sendto(seal_pose(KEY, seq0 + k, t, HAND, "camera"), address)
            if k % 50 == 1:
                y = wild[(k // 50) % len(wild)]
                pose = (150.0, y, y if abs(y) > 1e100 else 0.0, 0.0, 15.0, 0.0)
                camera.sendto(seal_pose(KEY, seq0 + 10**6 + k, t, pose, "camera"), address)
                camera.sendto(seal(KEY, "pose", (huge % (seq0 + 2 * 10**6 + k)).encode()), address)
            now = correction(client.exchange(4 * k))
            assert np.all(np.isfinite(now))
            assert np.all(np.abs(now - previous)[:3] <= step + 1e-9)  # no bang-bang
            previous = now
        camera.close()

    def refuse(constant):
        raise ValueError(constant)

    messages = []
    try:
        while True:
            body = unseal(KEY, "telemetry", receiver.recv(65536))  # a keyed cell seals it
            messages.append(json.loads(body, parse_constant=refuse))
    except TimeoutError:
        pass
    receiver.close()
    assert len(messages) >= 400
    last = messages[-1]["link"]["inputs"]
    summary = result["summary"]
    assert last["pose_refused_field"] == 8 == summary.pose["refused_reasons"]["field"]
    rejected = (
        summary.pose["filter"]["rejected_magnitude"] + summary.pose["filter"]["rejected_nonfinite"]
    )
    assert rejected == 8  # the six absurd frames' kinds, each refused by the filter's gates
    assert last["filter_accepted"] == summary.pose["filter"]["accepted"] > 0
    assert summary.pose["refused_from"] and all(":" in a for a in summary.pose["refused_from"])


def test_a_flood_waiting_at_a_robot_packet_is_read_after_the_reply_not_before():
    """What the telemetry of each cycle (sent after the reply) counts as read so far."""
    from teleweld.service._inputs import BEFORE_REPLY, MAX_PER_CYCLE

    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    receiver.settimeout(1.0)
    flood = 300
    with running(keyed_config(telemetry_port=receiver.getsockname()[1])) as (client, service, _):
        flooder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.exchange(0)  # the first drain: the start-up backlog
        client.exchange(4)
        time.sleep(0.2)  # the 4 ms cycle's own after-reply drain is done: the loop waits
        for _ in range(flood):  # queued between two robot packets
            flooder.sendto(b"junk", service.addresses["pose"])
        time.sleep(0.2)
        for k in (2, 3, 4):
            client.exchange(4 * k)
        flooder.close()
    received = []
    try:
        while True:
            body = unseal(KEY, "telemetry", receiver.recv(65536))
            received.append(json.loads(body)["link"]["inputs"]["pose_received"])
    except TimeoutError:
        pass
    receiver.close()
    # telemetry of the cycles at 4, 8, 12 and 16 ms: the flood arrived before the one at 8
    before, *flooded = received[-4:]
    assert np.diff([before, *flooded]).tolist() == [
        BEFORE_REPLY,  # read before the reply at 8 ms; the rest of its budget after it
        MAX_PER_CYCLE,  # 248 of the 8 ms cycle after its telemetry, 8 of the 12 ms before
        flood - MAX_PER_CYCLE - BEFORE_REPLY,  # the last 36
    ]


@pytest.mark.parametrize("others", [0, 32])
def test_without_a_key_32_other_sources_do_not_cut_the_pages_hold(others):
    """docs/security.md: a HOLD is never cut. Another local process names 32 footswitch
    sources (the keyless table's size, never evicted) before the page ever sent anything;
    the page's first HOLD must still stop the robot (as it does with no other source)."""
    with running(make_config()) as (client, service, result):
        address = service.addresses["footswitch"]
        pedal = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        client.exchange(0)
        for n in range(others):  # paced within the footswitch's limit (50/s, burst 10)
            pedal.sendto(encode_footswitch(1, f"panel-{n}"), address)
            if n % 2 == 1:
                time.sleep(0.15)
                client.exchange(8 + n)
        for _ in range(3):  # the page's hold, as it sends it (3 copies)
            pedal.sendto(encode_footswitch(7, "gui", "hold"), address)
        time.sleep(0.05)
        for k in range(5):
            client.exchange(200 + 4 * k)
        pedal.close()
    summary = result["summary"]
    holds = [e for e in summary.events if e["kind"] == "hold"]
    assert any("hold requested" in e["message"] for e in holds), summary.events
    assert summary.footswitch["refused_reasons"].get("table-full", 0) == 0
