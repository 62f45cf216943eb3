"""The correction limiter: no command sequence gets a reply past the total or step limit."""

import math
import xml.etree.ElementTree as ET
from decimal import Decimal

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleweld.robot import (
    CorrectionLimiter,
    CorrectionLimits,
    RsiResponder,
    parse_robot_packet,
)

AXES = "XYZABC"

any_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-20.0, max_value=20.0),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5.0, -5.0, 0.0]),
)
command = st.lists(any_float, min_size=6, max_size=6)
limit_value = st.floats(min_value=0.001, max_value=50.0)


@settings(max_examples=150, deadline=None)
@given(
    commands=st.lists(command, min_size=1, max_size=60),
    total=st.lists(limit_value, min_size=6, max_size=6),
    step=st.lists(limit_value, min_size=6, max_size=6),
)
def test_wire_never_exceeds_limits(commands, total, step):
    limits = CorrectionLimits(total=total, step=step)
    responder = RsiResponder(limits=limits)
    robot = parse_robot_packet(b"<Rob><IPOC>4</IPOC></Rob>")
    bound = [Decimal(repr(v)) for v in total]
    step_bound = [Decimal(repr(v)) for v in step]
    previous = [Decimal(0)] * 6
    for cmd in commands:
        reply = ET.fromstring(responder.respond(robot, cmd))
        rkorr = reply.find("RKorr")
        for i, axis in enumerate(AXES):
            text = rkorr.get(axis)
            assert "nan" not in text.lower() and "inf" not in text.lower()
            value = Decimal(text)
            assert abs(value) <= bound[i], (axis, text, total[i])
            assert abs(value - previous[i]) <= step_bound[i]
            if not math.isfinite(cmd[i]):
                assert value == previous[i]  # non-finite command: hold
            previous[i] = value


@settings(max_examples=100, deadline=None)
@given(commands=st.lists(command, min_size=1, max_size=40))
def test_reaches_a_reachable_target_and_flags(commands):
    limiter = CorrectionLimiter(CorrectionLimits(total=5.0, step=1.0))
    for cmd in commands:
        before = limiter.offset
        out = limiter.limit(cmd)
        for i in range(6):
            c = cmd[i]
            if not math.isfinite(c):
                assert out.held and out.offset[i] == before[i]
                continue
            target = min(max(c, -5.0), 5.0)
            if abs(c) > 5.0 + 5e-5:
                assert out.clamped_total
            if abs(target - before[i]) <= 1.0 - 1e-4:
                assert out.offset[i] == pytest.approx(target, abs=5e-5)  # within reach
            elif abs(target - before[i]) > 1.0 + 1e-4:
                assert out.clamped_step
                assert abs(out.offset[i] - before[i]) == pytest.approx(1.0)


def test_ramps_at_the_step_limit_then_holds():
    limiter = CorrectionLimiter(CorrectionLimits(total=5.0, step=1.0))
    xs = [limiter.limit([100.0, 0, 0, 0, 0, 0]).offset[0] for _ in range(8)]
    assert xs == [1.0, 2.0, 3.0, 4.0, 5.0, 5.0, 5.0, 5.0]
    out = limiter.limit([math.nan, 0, 0, 0, 0, 0])
    assert out.held and out.offset[0] == 5.0 and out.clamped
    out = limiter.limit([-math.inf, 0, 0, 0, 0, 0])
    assert out.held and out.offset[0] == 5.0


def test_arguments_checked():
    with pytest.raises(ValueError, match="total for Y must be finite and > 0"):
        CorrectionLimits(total=[1, 0, 1, 1, 1, 1])
    with pytest.raises(ValueError, match="step must have 6 values"):
        CorrectionLimits(step=[1, 2])
    with pytest.raises(ValueError, match="precision"):
        CorrectionLimiter(precision=0)
    with pytest.raises(ValueError, match="step limit for Z is below the wire resolution"):
        CorrectionLimiter(CorrectionLimits(step=[1, 1, 1e-5, 1, 1, 1]))
    with pytest.raises(ValueError, match="initial offset for X"):
        CorrectionLimiter(initial=[6, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="command must have 6 values"):
        CorrectionLimiter().limit([0, 0])
