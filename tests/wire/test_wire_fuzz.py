"""Every decoder of teleweld.wire lets only its declared error escape, whatever it is fed.

Hypothesis feeds arbitrary bytes, arbitrary JSON-shaped values (nested lists and objects,
huge integers, non-finite floats, wrong types) and near-valid messages with one field
replaced. The oracle is the contract itself: a decoder returns a message or raises
MessageError; nothing else (OverflowError, TypeError, RecursionError, ...) may escape.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleweld.control import InputBox
from teleweld.security import AuthenticatedReceiver, AuthError, seal
from teleweld.wire import (
    INPUT_REASONS,
    MESSAGE_REASONS,
    InputGate,
    InputRefusedError,
    MessageError,
    TelemetryEncoder,
    decode_footswitch,
    decode_pose,
    decode_telemetry,
    encode_pose,
    seal_pose,
)

DECODERS = (decode_pose, decode_footswitch, decode_telemetry)

scalars = (
    st.none()
    | st.booleans()
    | st.integers()
    | st.integers(min_value=10**300, max_value=10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
)
json_values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=30,
)

VALID = {
    "pose": {"v": 1, "type": "pose", "seq": 3, "t": 1.5, "pose": [1, 2, 3, 4, 5, 6]},
    "footswitch": {"v": 1, "type": "footswitch", "seq": 7, "source": "gui"},
    "telemetry": {
        "v": 1,
        "type": "telemetry",
        "cycle": 5,
        "t": 0.02,
        "state": "tracking",
        "phase": "running",
        "hand": [150, 0, 0, 0, 15, 0],
        "command": [445, 0, 892, 180, 0, 180],
        "margin_mm": 42.0,
        "near_edge": False,
        "box": {"center": [150, 0, 0], "size": [300, 300, 200], "warning_margin_mm": 30},
        "events": [],
        "alarms": [],
        "link": {"packets": 5, "late": 0, "malformed": 0, "watchdog": False},
    },
}
DECODER_OF = {"pose": decode_pose, "footswitch": decode_footswitch, "telemetry": decode_telemetry}


def _only_declared(decoder, data: bytes) -> None:
    try:
        decoder(data)
    except MessageError as exc:
        assert exc.reason in MESSAGE_REASONS


def _dumps(value) -> bytes:
    return json.dumps(value, allow_nan=True).encode()


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=3000))
def test_arbitrary_bytes_raise_only_message_error(data):
    for decoder in DECODERS:
        _only_declared(decoder, data)


@settings(max_examples=300, deadline=None)
@given(json_values)
def test_arbitrary_json_values_raise_only_message_error(value):
    for decoder in DECODERS:
        _only_declared(decoder, _dumps(value))


@settings(max_examples=500, deadline=None)
@given(st.sampled_from(sorted(VALID)), st.data())
def test_a_valid_message_with_one_field_replaced_raises_only_message_error(kind, data):
    message = json.loads(json.dumps(VALID[kind]))
    key = data.draw(st.sampled_from([*sorted(message), "extra"]))
    message[key] = data.draw(json_values)
    _only_declared(DECODER_OF[kind], _dumps(message))


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(sorted(VALID)), st.data())
def test_nested_junk_inside_lists_raises_only_message_error(kind, data):
    message = json.loads(json.dumps(VALID[kind]))
    lists = [k for k, v in message.items() if isinstance(v, list)]
    if not lists:
        return
    key = data.draw(st.sampled_from(lists))
    message[key] = data.draw(st.lists(json_values, min_size=0, max_size=8))
    _only_declared(DECODER_OF[kind], _dumps(message))


@pytest.mark.parametrize(
    "text",
    [
        '{"v":1,"type":"pose","seq":1,"t":1' + "0" * 400 + ',"pose":[1,2,3,4,5,6]}',
        '{"v":1,"type":"pose","seq":1,"t":0,"pose":[1' + "0" * 400 + ",2,3,4,5,6]}",
        '{"v":1,"type":"pose","seq":1' + "0" * 400 + ',"t":0,"pose":[1,2,3,4,5,6]}',
        '{"v":1,"type":"pose","seq":1,"t":1e400,"pose":[1,2,3,4,5,6]}',
        '{"v":1,"type":"pose","seq":1,"t":-Infinity,"pose":[1,2,3,4,5,6]}',
        '{"v":1,"type":"pose","seq":1,"t":0,"pose":[NaN,2,3,4,5,6]}',
        '{"v":1,"type":"pose","seq":1,"t":0,"pose":' + "[" * 900 + "]" * 900 + "}",
        '{"v":1' + "0" * 1900 + ',"type":"pose"}',
    ],
)
def test_the_numbers_that_once_killed_serve_are_dropped_as_field_errors(text):
    with pytest.raises(MessageError) as info:
        decode_pose(text.encode())
    assert info.value.reason in ("field", "json", "version")


def test_a_400_digit_integer_is_a_field_error_naming_the_field():
    data = ('{"v":1,"type":"pose","seq":1,"t":1' + "0" * 400 + ',"pose":[1,2,3,4,5,6]}').encode()
    with pytest.raises(MessageError, match='"t" is') as info:
        decode_pose(data)
    assert info.value.reason == "field"


finite_or_not = st.floats(allow_nan=True, allow_infinity=True) | st.floats(-1e6, 1e6)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(finite_or_not, min_size=6, max_size=6),
    st.none() | finite_or_not,
    st.dictionaries(st.text(max_size=5), finite_or_not | st.text(max_size=5), max_size=4),
)
def test_telemetry_is_always_strict_json_even_from_non_finite_inputs(hand, margin, details):
    encoder = TelemetryEncoder(InputBox())
    encoder.add_event(1.0, "fit", "fitted", details)
    encoder.add_alarm(1.0, "watchdog", "silent", severity="critical")
    data = encoder.encode(
        5, 0.02, "tracking", hand, [445.0, 0, 892, 180, 0, 180], margin, False, 5, 0, 0, False
    )

    def refuse(constant):  # strict JSON: NaN, Infinity and -Infinity are not JSON
        raise ValueError(f"non-standard constant {constant}")

    message = json.loads(data, parse_constant=refuse)
    if not all(math.isfinite(v) for v in hand):
        assert message["hand"] is None
    if margin is None or not math.isfinite(margin):
        assert message["margin_mm"] is None
    assert decode_telemetry(data)["command"] == [445.0, 0.0, 892.0, 180.0, 0.0, 180.0]


def test_telemetry_refuses_a_non_finite_command():
    encoder = TelemetryEncoder(InputBox())
    with pytest.raises(ValueError, match="finite t and command"):
        encoder.encode(1, 0.0, "tracking", None, [math.nan] * 6, None, False, 0, 0, 0, False)


def test_encoders_round_trip_through_the_decoders():
    data = encode_pose(2**40, 12.25, [150.0, -1.0, 2.5, 0.0, 15.0, 0.0], "camera")
    message = decode_pose(data)
    assert (message.seq, message.t, message.source) == (2**40, 12.25, "camera")
    assert message.pose == (150.0, -1.0, 2.5, 0.0, 15.0, 0.0)


# --- sealed datagrams through the input gate (docs/security.md) -----------------------

GATE_KEY = bytes(range(32))


def _gate_only_declared(gate, datagram: bytes, address=("127.0.0.1", 5000), now=1.0):
    try:
        message = gate.receive(datagram, address, now)
    except InputRefusedError as exc:
        assert exc.reason in INPUT_REASONS
        return None
    except Exception as exc:  # pragma: no cover - the failure this test looks for
        raise AssertionError(f"{type(exc).__name__} escaped the gate: {exc}") from exc
    return message


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(["pose", "footswitch"]), st.booleans(), st.binary(max_size=2200))
def test_arbitrary_bytes_through_a_gate_raise_only_its_declared_error(role, keyed, data):
    gate = InputGate(role, GATE_KEY if keyed else None)
    _gate_only_declared(gate, data)


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(["pose", "footswitch"]), st.data())
def test_sealed_bodies_of_any_content_raise_only_the_declared_error(role, data):
    """The tag is right, so the parser, the source check and the replay window all run."""
    message = json.loads(json.dumps(VALID[role]))
    message["source"] = "camera"
    key = data.draw(st.sampled_from([*sorted(message), "extra"]))
    message[key] = data.draw(json_values)
    gate = InputGate(role, GATE_KEY)
    body = _dumps(message) if data.draw(st.booleans()) else data.draw(st.binary(max_size=2100))
    _gate_only_declared(gate, seal(GATE_KEY, role, body))


def test_a_sealed_pose_is_admitted_once_and_its_replay_refused():
    gate = InputGate("pose", GATE_KEY)
    datagram = seal_pose(GATE_KEY, 10**15, 1.0, (150, 0, 0, 0, 15, 0), "camera")
    assert gate.receive(datagram, ("127.0.0.1", 1), 1.0).pose == (150, 0, 0, 0, 15, 0)
    with pytest.raises(InputRefusedError) as info:
        gate.receive(datagram, ("127.0.0.1", 1), 1.1)
    assert info.value.reason == "duplicate"
    # the same bytes without the tag, or sealed for the other port, or with another key
    for forged in (
        datagram[:-32],
        seal(GATE_KEY, "footswitch", datagram[:-32]),
        seal(bytes(32), "pose", datagram[:-32]),
    ):
        with pytest.raises(InputRefusedError) as info:
            gate.receive(forged, ("127.0.0.1", 2), 1.2)
        assert info.value.reason == "bad-mac"


def test_with_a_key_a_pose_needs_a_source_without_one_it_may_omit_it():
    body = encode_pose(5, 1.0, (150, 0, 0, 0, 15, 0), source=None)
    with pytest.raises(InputRefusedError) as info:
        InputGate("pose", GATE_KEY).receive(seal(GATE_KEY, "pose", body), "a", 0.0)
    assert info.value.reason == "bad-source"
    assert InputGate("pose", None).receive(body, "a", 0.0).source is None


def test_the_400_digit_integer_sealed_is_a_field_error_not_a_crash():
    body = ('{"v":1,"type":"pose","seq":1,"source":"camera","t":1' + "0" * 400 + "}").encode()
    with pytest.raises(InputRefusedError) as info:
        InputGate("pose", GATE_KEY).receive(seal(GATE_KEY, "pose", body), "a", 0.0)
    assert info.value.reason == "field"


@settings(max_examples=300, deadline=None)
@given(st.booleans(), st.binary(max_size=2200), json_values, json_values)
def test_the_security_layer_raises_only_auth_error(keyed, data, source, seq):
    """AuthenticatedReceiver.open on any bytes, admit on any decoded source and seq."""
    receiver = AuthenticatedReceiver("pose", GATE_KEY if keyed else None)
    for step in (
        lambda: receiver.open(data, ("127.0.0.1", 1), 0.0),
        lambda: receiver.admit(source, seq, ("127.0.0.1", 1), 0.0),
    ):
        try:
            step()
        except AuthError as exc:
            assert exc.reason in INPUT_REASONS


def test_a_footswitch_datagram_carries_a_press_or_a_hold():
    from teleweld.wire import MessageError, decode_footswitch, encode_footswitch

    assert decode_footswitch(encode_footswitch(3, "gui")).action == "press"
    assert decode_footswitch(encode_footswitch(4, "gui", "hold")).action == "hold"
    # as docs/wire-formats.md writes it, without the library's encoder
    hold = json.dumps({"v": 1, "type": "footswitch", "seq": 5, "source": "gui", "action": "hold"})
    assert decode_footswitch(hold.encode()).action == "hold"
    bad = json.dumps({"v": 1, "type": "footswitch", "seq": 5, "source": "gui", "action": "stop"})
    with pytest.raises(MessageError, match='"action" is'):
        decode_footswitch(bad.encode())
