"""The receiving order of docs/security.md, end to end on byte strings (no sockets).

A camera seals 50 Hz pose bodies with the cell's key; forged, replayed, tampered and
flooded datagrams arrive in between. The truth is the sender's own list of what it sent.
"""

import json

import numpy as np
import pytest

from teleweld.security import (
    MAC_BYTES,
    MAX_BODY_BYTES,
    AuthenticatedReceiver,
    AuthError,
    SequenceCounter,
    seal,
)

KEY = bytes(range(32))
CAMERA = ("10.0.0.5", 40000)


def body(source: str, seq: int, t: float) -> bytes:
    message = {"v": 1, "type": "pose", "source": source, "seq": seq, "t": t,
               "pose": [150.0, 0.0, 0.0, 0.0, 15.0, 0.0]}  # fmt: skip
    return json.dumps(message).encode()


def receive(rx, datagram, address, now):
    """What a loop does: open, decode, admit; the admitted message or the refusal reason."""
    try:
        message = json.loads(rx.open(datagram, address, now))
        rx.admit(message["source"], message["seq"], address, now)
    except AuthError as exc:
        return exc.reason
    return message


def test_the_camera_gets_every_frame_through_a_flood_of_forgeries_and_replays():
    rx = AuthenticatedReceiver("pose", KEY)
    rng = np.random.default_rng(4303)
    seq = SequenceCounter(1_765_500_000_000_000_000)
    sent, taken, refused = [], [], []
    recorded = []
    for k in range(500):  # 10 s at 50 Hz
        now = 0.02 * k
        datagram = seal(KEY, "pose", body("camera", seq.next(), now))
        sent.append(datagram)
        recorded.append(datagram)
        for _ in range(40):  # 2000 datagrams per second of attack around each frame
            kind = rng.integers(4)
            address = (f"10.0.{rng.integers(256)}.{rng.integers(256)}", int(rng.integers(65536)))
            if kind == 0:  # forged: the right form, a wrong key
                attack = seal(bytes(32), "pose", body("camera", seq._next + 5, now))
            elif kind == 1:  # replay of an earlier frame, from the camera's own address
                attack, address = recorded[int(rng.integers(len(recorded)))], CAMERA
            elif kind == 2:  # one bit flipped in a real frame
                flipped = bytearray(datagram)
                flipped[int(rng.integers(len(flipped)))] ^= 1 << int(rng.integers(8))
                attack = bytes(flipped)
            else:  # junk
                attack = rng.bytes(int(rng.integers(0, 3000)))
            result = receive(rx, attack, address, now)
            assert not isinstance(result, dict) or result["seq"] not in {m["seq"] for m in taken}, (
                "a datagram was taken twice"
            )
            if isinstance(result, dict):
                taken.append(result)
            else:
                refused.append(result)
        result = receive(rx, datagram, CAMERA, now + 0.001)
        if isinstance(result, dict):
            taken.append(result)
        else:
            refused.append(result)
    # every frame the camera sent was taken exactly once -- the original or a replay that
    # beat it to the receiver -- and nothing else was
    assert sorted(m["seq"] for m in taken) == [json.loads(d[:-MAC_BYTES])["seq"] for d in sent]
    assert set(refused) <= {"bad-mac", "short", "oversize", "duplicate", "too-old"}
    assert rx.counts["admitted"] == len(sent)


def test_a_datagram_for_the_other_role_is_refused():
    rx = AuthenticatedReceiver("footswitch", KEY)
    press = json.dumps({"v": 1, "type": "footswitch", "source": "gui", "seq": 1}).encode()
    assert receive(rx, seal(KEY, "pose", press), CAMERA, 0.0) == "bad-mac"
    assert isinstance(receive(rx, seal(KEY, "footswitch", press), CAMERA, 0.0), dict)
    assert receive(rx, seal(KEY, "footswitch", press), CAMERA, 0.0) == "duplicate"  # repeated press


def test_size_limits_and_source_names():
    rx = AuthenticatedReceiver("pose", KEY)
    big = b"x" * (MAX_BODY_BYTES + 1)
    assert receive(rx, seal(KEY, "pose", big), CAMERA, 0.0) == "oversize"
    assert receive(rx, b"x" * MAC_BYTES, CAMERA, 0.0) == "short"
    for source in ("", "x" * 65, "new\nline", 7):
        with pytest.raises(AuthError) as info:
            rx.admit(source, 1, CAMERA, 0.0)
        assert info.value.reason == "bad-source"
    assert rx.counts["bad-source"] == 4


def test_without_a_key_the_rate_limit_still_holds_per_address():
    rx = AuthenticatedReceiver("pose", None, rate=50.0, burst=5.0, unauthenticated_rate=1000.0)
    frame = body("camera", 1, 0.0)
    results = [receive(rx, frame, CAMERA, 0.0) for _ in range(8)]
    assert results.count("rate-limited") == 3  # burst 5 at one instant
    assert isinstance(receive(rx, frame, ("127.0.0.1", 1), 0.0), dict)  # another address


def test_sequence_counter_survives_a_restart():
    first = SequenceCounter(1_000_000_000_000)
    before = [first.next() for _ in range(50)]
    restarted = SequenceCounter(1_000_000_000_000 + 2_000_000)  # 2 ms later, 50 frames sent
    assert restarted.next() > before[-1]
    with pytest.raises(ValueError, match="start_ns must be an integer >= 0"):
        SequenceCounter(-1)


def test_a_key_holder_flooding_new_numbers_is_held_to_its_bucket():
    rx = AuthenticatedReceiver("pose", KEY, rate=100.0, burst=20.0)
    seq = SequenceCounter(0)
    results = [receive(rx, seal(KEY, "pose", body("pen", seq.next(), 0.0)), CAMERA, 0.0)
               for _ in range(50)]  # fmt: skip
    assert sum(isinstance(r, dict) for r in results) == 20  # the burst
    assert results.count("rate-limited") == 30
    # and the camera, another source, is not affected by the pen's empty bucket
    assert isinstance(receive(rx, seal(KEY, "pose", body("camera", 1, 0.0)), CAMERA, 0.0), dict)
