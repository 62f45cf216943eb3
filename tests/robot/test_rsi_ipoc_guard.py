"""The per-cycle step by the robot's clock (:class:`teleweld.robot.IpocStepGuard`).

Truths: the rule itself, checked pair by pair on what was kept (every two replies ``k``
robot cycles apart by IPOC differ by at most ``k`` steps per axis); a genuine robot's
stream (IPOC +4, each value within one step of the one before) is never changed; a
repeated IPOC gets exactly its value; and where the intervals have no common point (only
after the IPOC's unit changed) the value of the nearest IPOC below.
"""

from __future__ import annotations

import math
import random

import pytest

from teleweld.robot import CorrectionLimiter, CorrectionLimits, IpocStepGuard

STEP = (10, 10, 10, 5, 5, 5)


def lipschitz_violations(kept, step, unit):
    """Pairs of kept (ipoc, value) farther apart than the step times their robot cycles."""
    bad = []
    for a, (i, v) in enumerate(kept):
        for j, w in kept[a + 1 :]:
            cycles = math.ceil(abs(i - j) / unit)
            if any(abs(x - y) > s * cycles for x, y, s in zip(v, w, step, strict=True)):
                bad.append((i, j))
    return bad


def test_a_genuine_stream_is_never_changed():
    rng = random.Random(1)
    guard = IpocStepGuard(STEP, unit=4)
    value, ipoc = [0] * 6, 5000
    for _ in range(3000):
        ipoc += 8 if rng.random() < 0.02 else 4  # now and then a packet lost
        value = [x + rng.randint(-s, s) for x, s in zip(value, STEP, strict=True)]
        sent, changed = guard.clamp(ipoc, value)
        assert not changed and list(sent) == value
    assert guard.clamped == 0 and guard.conflicts == 0


@pytest.mark.parametrize("seed", range(5))
def test_forged_ipocs_keep_every_pair_within_the_step_per_robot_cycle(seed):
    rng = random.Random(seed)
    guard = IpocStepGuard(STEP, unit=4, window=64)
    kept: list[tuple[int, tuple[int, ...]]] = []
    real, last = 1000, [0] * 6
    for _ in range(600):
        real += 4
        for ipoc in (
            real,
            rng.choice(
                [real + 3, real + 4, real, real + 400, real - 40, real + rng.randint(-9, 9)]
            ),
        ):
            # the limiter's rule: one step from the last reply sent, in a random direction
            want = [x + rng.choice((-s, s)) for x, s in zip(last, STEP, strict=True)]
            repeated = guard.sent_for(ipoc)
            sent, _changed = guard.clamp(ipoc, want)
            if repeated is not None:
                assert sent == repeated  # exactly the value already sent for it
            else:
                kept = [*kept, (ipoc, sent)][-64:]
            last = list(sent)
    assert guard.conflicts == 0  # the intervals always had a common point (same unit)
    assert guard.clamped > 100  # the forger's IPOCs did need the rule
    assert lipschitz_violations(kept, STEP, 4) == []


def test_two_replies_the_robot_applies_one_cycle_apart_differ_by_one_step():
    guard = IpocStepGuard(STEP, unit=4)
    guard.clamp(100, (0,) * 6)
    guard.clamp(103, (10, 10, 10, 5, 5, 5))  # forged, one step on
    sent, changed = guard.clamp(104, (20, 20, 20, 10, 10, 10))  # a second step: cut
    assert changed and sent == (10, 10, 10, 5, 5, 5)
    sent, changed = guard.clamp(104, (0,) * 6)  # the IPOC again: its value
    assert changed and sent == (10, 10, 10, 5, 5, 5)
    assert guard.sent_for(104) == sent and guard.sent_for(108) is None


def test_without_a_common_point_it_holds_the_value_of_the_nearest_ipoc_below():
    guard = IpocStepGuard((1,) * 6, unit=1)  # the unit not yet known: 1
    guard.clamp(0, (0,) * 6)
    guard.clamp(4, (4,) * 6)  # four cycles at unit 1
    guard.unit = 4  # learned: one cycle; 0 and 4 are now 4 steps apart in one cycle
    sent, changed = guard.clamp(2, (2,) * 6)  # within 1 of 0 and of 4: impossible
    assert changed and sent == (0,) * 6 and guard.conflicts == 1


def test_reset_forgets_and_validation_names_the_field():
    guard = IpocStepGuard(STEP, unit=4)
    guard.clamp(100, (0,) * 6)
    guard.reset(unit=1)
    assert guard.sent_for(100) is None and guard.unit == 1
    assert guard.clamp(101, (500,) * 6) == ((500,) * 6, False)  # nothing kept: no rule
    with pytest.raises(ValueError, match="step"):
        IpocStepGuard((1, 1, 1, 1, 1, 0))
    with pytest.raises(ValueError, match="unit"):
        IpocStepGuard(STEP, unit=0)
    with pytest.raises(ValueError, match="window"):
        IpocStepGuard(STEP, window=0)


def test_the_limiter_goes_on_from_the_value_sent_instead():
    limiter = CorrectionLimiter(CorrectionLimits(total=5.0, step=1.0), precision=1)
    limiter.limit([1.0, 0, 0, 0, 0, 0])  # 1.0
    limiter.replace_last((0,) * 6)  # the guard sent 0 instead
    assert limiter.offset_steps == (0,) * 6
    assert limiter.limit([3.0, 0, 0, 0, 0, 0]).offset[0] == 1.0  # one step from what was sent
    with pytest.raises(ValueError, match="total"):
        limiter.replace_last((51, 0, 0, 0, 0, 0))
