"""The correction ramp: the sent offsets keep the speed and change limits, follow a command
inside them exactly, and catch up after a backlog about as fast as physics allows.

Truths: the limits themselves (checked on the integer grid the limiter sends), a closed-form
command inside the ramp, the closed-form time-optimal rest-to-rest time (bang-coast-bang),
the braking series ``s + (s - A) + (s - 2A) + ...`` and the control package's own
:class:`~teleweld.control.MotionLimiter` as an independent producer of legitimate commands.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleweld.control import MotionLimiter, MotionLimits
from teleweld.robot import CorrectionLimiter, CorrectionLimits, CorrectionRamp, braking_step

SCALE = 10**4  # the default precision: 0.1 µm / 0.0001 deg
SPEED_SLACK = 3  # grid units: the ramp's documented slack for rounding
CHANGE_SLACK = 5

finite = st.floats(min_value=-20.0, max_value=20.0)
special = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0])


@st.composite
def command_sequences(draw):
    """Random walks, jumps, non-finite holds and totals beyond the limit, per axis."""
    n = draw(st.integers(1, 120))
    start = draw(st.lists(finite, min_size=6, max_size=6))
    sigma = draw(st.floats(0.0, 2.0))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    walk = np.array(start) + np.cumsum(rng.normal(0.0, sigma, (n, 6)), axis=0)
    jumps = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, 5), finite), max_size=8))
    for k, i, value in jumps:
        walk[k:, i] += value
    out = walk.tolist()
    holes = draw(
        st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, 5), special), max_size=10)
    )
    for k, i, value in holes:
        out[k][i] = value
    return out


ramps = st.builds(
    CorrectionRamp,
    speed=st.floats(0.01, 3.0),
    change=st.floats(0.001, 1.0),
    angle_speed=st.lists(st.floats(0.01, 2.0), min_size=3, max_size=3),
    angle_change=st.lists(st.floats(0.001, 0.5), min_size=3, max_size=3),
    restart_from_rest=st.booleans(),
)


@settings(max_examples=200, deadline=None)
@given(
    commands=command_sequences(),
    ramp=ramps,
    total=st.lists(st.floats(0.5, 30.0), min_size=6, max_size=6),
    step=st.lists(st.floats(0.01, 2.0), min_size=6, max_size=6),
)
def test_sent_offsets_keep_every_limit(commands, ramp, total, step):
    limiter = CorrectionLimiter(CorrectionLimits(total=total, step=step), ramp)
    total_units = [math.floor(t * SCALE) for t in total]
    step_units = [math.floor(s * SCALE) for s in step]
    speed = ramp.speed * SCALE + SPEED_SLACK
    change = ramp.change * SCALE + CHANGE_SLACK
    angle_speed = [v * SCALE + SPEED_SLACK for v in ramp.angle_speed]
    angle_change = [v * SCALE + CHANGE_SLACK for v in ramp.angle_change]
    previous = np.zeros(6, dtype=np.int64)
    velocity = np.zeros(6, dtype=np.int64)  # from rest
    for cmd in commands:
        out = limiter.limit(cmd)
        assert all(math.isfinite(v) for v in out.offset)
        sent = np.array(out.steps, dtype=np.int64)
        np.testing.assert_array_equal(sent, np.round(np.array(out.offset) * SCALE))
        step_now = sent - previous
        assert np.all(np.abs(sent) <= total_units), (sent, total_units)
        assert np.all(np.abs(step_now) <= step_units)
        assert np.linalg.norm(step_now[:3]) <= speed
        assert np.linalg.norm((step_now - velocity)[:3]) <= change
        for i in range(3):
            assert abs(step_now[3 + i]) <= angle_speed[i]
            assert abs(step_now[3 + i] - velocity[3 + i]) <= angle_change[i]
        previous, velocity = sent, step_now


@settings(max_examples=100, deadline=None)
@given(
    commands=st.lists(
        st.tuples(st.floats(-30.0, 30.0, allow_nan=False), st.booleans()), min_size=1, max_size=80
    ),
    ramp=ramps,
)
def test_lost_replies_the_step_rule_wins(commands, ramp):
    """Under keep_unconfirmed the offset stays within one step of whatever the robot may
    hold (the last confirmed offset and every one sent since), ramp or not."""
    limiter = CorrectionLimiter(CorrectionLimits(total=20.0, step=1.0), ramp)
    held, last = {0}, 0
    for value, lost in commands:
        if lost:
            limiter.keep_unconfirmed()
            held |= {last}
        else:
            held = {last}
        out = limiter.limit([value, 0, 0, 0, 0, 0])
        new = out.steps[0]
        assert abs(new) <= 20 * SCALE
        assert all(abs(new - h) <= SCALE for h in held)
        last = new


@settings(max_examples=150, deadline=None)
@given(
    steps=st.lists(
        st.tuples(
            st.lists(st.floats(-1.5, 1.5), min_size=6, max_size=6),
            st.booleans(),
        ),
        min_size=1,
        max_size=80,
    )
)
def test_after_lost_replies_the_robot_restarts_near_where_it_stood(steps):
    """A robot that misses replies stands still at the last offset it applied. With the
    ramp restarting from rest, the first offset it gets after the loss is at most one
    change of the ramp from
    there per axis (X Y Z: A/sqrt(3), so the norm is at most A) -- or, if the step it did
    not take was longer than two of those, half that step (the middle of the two offsets
    it may hold). Without the ramp it could be a whole step (1 mm)."""
    ramp = CorrectionRamp(1.0, 0.32, 1.0, 0.08, restart_from_rest=True)
    reach = [math.floor(0.32 * SCALE / math.sqrt(3))] * 3 + [math.floor(0.08 * SCALE)] * 3
    limiter = CorrectionLimiter(CorrectionLimits(total=50.0, step=1.0), ramp)
    command = np.zeros(6)
    robot = np.zeros(6, dtype=np.int64)  # where it stands (grid units)
    sent = np.zeros(6, dtype=np.int64)
    missed = None  # the step it did not take, while its replies are lost
    was_lost = False
    for delta, lost in steps:
        command = command + delta
        if was_lost:
            limiter.keep_unconfirmed()
        previous, sent = sent, np.array(limiter.limit(command.tolist()).steps)
        if lost:
            if missed is None:
                missed = np.abs(sent - previous)
        else:
            if missed is not None:
                allowed = np.maximum(reach, (missed + 1) // 2)
                assert np.all(np.abs(sent - robot) <= allowed), (sent - robot, allowed)
                missed = None
            robot = sent
        was_lost = lost


def _smooth_command(ramp, cycles):
    """X Y Z and A B C as R·(1 - cos(w·k)): at rest at k = 0, each axis at 90 % of the
    ramp (X Y Z: of the norm over sqrt(3), so the norms stay at 90 % at worst). Per cycle
    a sinusoid R·cos(w·k) moves at most R·w and changes its step by at most R·w²."""
    k = np.arange(cycles)[:, None]
    speed = np.array([ramp.speed / math.sqrt(3)] * 3 + list(ramp.angle_speed)) * 0.9
    change = np.array([ramp.change / math.sqrt(3)] * 3 + list(ramp.angle_change)) * 0.9
    w = change / speed * np.array([1.0, 0.7, 0.45, 1.0, 0.8, 0.6])
    radius = np.minimum(speed / w, change / w**2)
    return radius * (1.0 - np.cos(w * k + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])))


def test_a_command_inside_the_ramp_is_sent_exactly():
    ramp = CorrectionRamp.per_second(250.0, 20000.0, 90.0, 5000.0, cycle_time=0.004)
    limiter = CorrectionLimiter(CorrectionLimits(total=50.0, step=1.0), ramp)
    command = _smooth_command(ramp, 3000)
    assert np.abs(command).max() > 1.0  # metres of motion, not a standstill
    for row in command:
        out = limiter.limit(row.tolist())
        assert out.steps == tuple(round(v * SCALE) for v in row)  # the command on the grid
        assert not out.clamped


def test_a_motion_limiter_command_is_sent_exactly():
    """The cell's own limiter (an independent implementation of the same limits) makes
    legitimate commands from a jumpy random target; the ramp of the same limits never
    touches them."""
    limits = MotionLimits()
    dt = 0.004
    motion = MotionLimiter(limits, dt)
    start = np.array([445.0, 0.0, 700.0, 0.0, 90.0, 0.0])
    motion.reset(start)
    ramp = CorrectionRamp.per_second(
        limits.max_speed_mm_s,
        limits.max_acceleration_mm_s2,
        limits.max_angular_speed_deg_s,
        limits.max_angular_acceleration_deg_s2,
        dt,
    )
    limiter = CorrectionLimiter(CorrectionLimits(total=300.0, step=1.0), ramp)
    rng = np.random.default_rng(7)
    target = start.copy()
    touched = 0
    for k in range(4000):
        if k % 200 == 0:  # a new target far away: the motion limiter saturates
            target = start + rng.uniform(-80.0, 80.0, 6) * np.array([1, 1, 1, 0.2, 0.2, 0.2])
        pose, _ = motion.step(target + rng.normal(0.0, 0.5, 6))
        correction = pose - start
        out = limiter.limit(correction.tolist())
        touched += out.steps != tuple(round(v * SCALE) for v in correction)
    assert touched == 0


def _rest_to_rest_cycles(distance, speed, change):
    """Bang-coast-bang: the time-optimal rest-to-rest move (continuous, in cycles)."""
    if distance >= speed**2 / change:
        return distance / speed + speed / change
    return 2.0 * math.sqrt(distance / change)


@pytest.mark.parametrize(
    ("direction", "speed", "change"),
    [
        ((1.0, 0.0, 0.0), 1.0, 0.32),  # serve's defaults: 250 mm/s, 20 m/s², 4 ms
        ((1.0, -1.0, 1.0), 1.0, 0.32),  # diagonal: the norm, not each axis, is limited
        ((0.0, 1.0, 0.0), 0.4, 0.05),
        ((0.0, 0.0, -1.0), 2.0, 0.1),  # never reaches its speed limit: bang-bang
    ],
)
def test_catch_up_after_a_10_mm_jump_is_near_time_optimal(direction, speed, change):
    u = np.array(direction) / np.linalg.norm(direction)
    goal = 10.0 * u
    ramp = CorrectionRamp(speed, change, 1.0, 1.0)
    limiter = CorrectionLimiter(CorrectionLimits(total=50.0, step=2.0), ramp)
    command = [*goal, 0.0, 0.0, 0.0]
    goal_units = np.round(goal * SCALE)
    offsets = []
    for _ in range(400):
        offsets.append(np.array(limiter.limit(command).steps[:3], dtype=float))
    offsets = np.array(offsets)
    along = offsets @ u / SCALE
    assert along.max() - 10.0 <= change + 1e-9  # overshoot: at most one cycle's change
    within = np.all(np.abs(offsets - goal_units) <= 1, axis=1)
    rejoined = int(np.argmax(within)) + 1  # cycles until within one grid unit
    assert within[rejoined - 1 :].all()  # and stays
    optimum = _rest_to_rest_cycles(10.0, speed, change)
    assert optimum - 2 <= rejoined <= optimum + 2, (rejoined, optimum)


def test_a_non_finite_axis_comes_to_rest_within_the_ramp():
    ramp = CorrectionRamp(1.0, 0.32, 1.0, 1.0)
    limiter = CorrectionLimiter(CorrectionLimits(total=50.0, step=1.0), ramp)
    x = [limiter.limit([30.0, 0, 0, 0, 0, 0]).offset[0] for _ in range(10)]
    assert x[-1] - x[-2] == pytest.approx(1.0)  # cruising
    held = [limiter.limit([math.nan, 0, 0, 0, 0, 0]) for _ in range(10)]
    assert all(h.held for h in held)
    xs = np.array(x[-2:] + [h.offset[0] for h in held])
    steps = np.diff(xs)
    assert np.all(np.abs(np.diff(steps)) <= 0.32 + 5e-4)  # no dead stop
    assert steps[-1] == 0.0 and np.all(steps >= 0.0)  # braked to rest, no way back
    # from 1 mm per cycle at 0.32 per cycle²: 0.68 + 0.36 + 0.04 mm at most
    assert xs[-1] - xs[1] <= 0.68 + 0.36 + 0.04 + 1e-3


def test_reset_starts_from_rest():
    ramp = CorrectionRamp(1.0, 0.32, 1.0, 1.0)
    limiter = CorrectionLimiter(CorrectionLimits(total=50.0, step=1.0), ramp)
    for _ in range(10):
        limiter.limit([30.0, 0, 0, 0, 0, 0])
    limiter.reset([2.0, 0, 0, 0, 0, 0])
    out = limiter.limit([30.0, 0, 0, 0, 0, 0])
    assert out.offset[0] - 2.0 <= 0.32 + 5e-4 and out.ramped  # one change from rest
    assert limiter.limit([30.0, 0, 0, 0, 0, 0]).offset[0] - out.offset[0] <= 0.64 + 5e-4


def test_ramp_per_second_is_per_cycle():
    ramp = CorrectionRamp.per_second(250.0, 20000.0, 90.0, [5000.0, 2500.0, 1250.0], 0.004)
    assert ramp.speed == pytest.approx(1.0)  # 250 mm/s x 4 ms
    assert ramp.change == pytest.approx(0.32)  # 20 m/s² x (4 ms)²
    assert ramp.angle_speed == pytest.approx((0.36,) * 3)
    assert ramp.angle_change == pytest.approx((0.08, 0.04, 0.02))
    with pytest.raises(ValueError, match="cycle_time must be finite and > 0"):
        CorrectionRamp.per_second(250.0, 20000.0, 90.0, 5000.0, 0.0)
    with pytest.raises(ValueError, match="change must be finite and > 0"):
        CorrectionRamp(1.0, math.nan, 1.0, 1.0)
    with pytest.raises(ValueError, match="angle_speed must have 3 values"):
        CorrectionRamp(1.0, 1.0, [1.0, 1.0], 1.0)
    with pytest.raises(ValueError, match="angle_change for B must be finite and > 0"):
        CorrectionRamp(1.0, 1.0, 1.0, [1.0, -1.0, 1.0])


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 1e4), st.floats(1e-3, 10.0))
def test_braking_step_inverts_the_braking_series(step, change):
    """From a step s, braking by `change` each cycle covers s + (s - A) + ... (positive
    terms): braking_step of that distance is s again; below one change it is deadbeat."""
    distance, s = 0.0, step
    terms = 0
    while s > 0.0 and terms < 20000:
        distance, s, terms = distance + s, s - change, terms + 1
    assume_ok = terms < 20000
    if assume_ok:
        assert braking_step(distance, change) == pytest.approx(step, rel=1e-9, abs=1e-9)
    small = min(distance, change)
    assert braking_step(small, change) == pytest.approx(small, rel=1e-12, abs=1e-12)
    assert braking_step(0.0, change) == 0.0 and braking_step(-1.0, change) == 0.0
