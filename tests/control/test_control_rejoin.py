"""Start-up and return after an input loss, jerky input: the command stays between robot and hand.

When the hand goes live (at start-up, or back after a loss) the command rejoins it by a
weight, c(k) = c₀ + W(k)·(h(k) − h₀) from a standstill, with 0 ≤ W ≤ 1 rising (the
hand-back pair's weight, teleweld.control.Rejoin). Truths independent of the controller:

- a replay of a real loaded-machine start (the hand's filtered poses, frames in bursts):
  the hand went +6 mm along z in its first 0.1 s and came back; on main the command went
  13 mm the other way (the pair added to the hand carried the velocity of the ten jerky
  live poses). Now, on every axis, the command's displacement since the blend's start lies
  between 0 and the hand's own, cycle by cycle.
- a hand moving on a line at a constant velocity v whose frames (one per 4 ms) arrive in
  bursts of 1-8 per cycle with gaps (the pose is the latest frame that arrived, so it lags
  the true hand by its age): on every axis, with s = sign(vᵢ), the command never moves
  against v by more than |vᵢ|·(largest age of the pose during the blend) -- the hand's own
  jitter -- and is never ahead of the true hand plus the offset at all:
  s·(cᵢ(k) − cᵢ(k₀)) ≥ −|vᵢ|·max age,  s·(cᵢ(k) − xᵢ(k) − oᵢ) ≤ 0, o = c(k₀) − h(k₀),
  since h(k) − h₀ = v·(t_h(k) − t_h(0)) is behind x(k) − h₀ ≥ 0 and W ∈ [0, 1].
  It starts with the robot's own (zero) velocity and acceleration, the limiter never acts,
  and from the blend's end (at most 2 s) the command is the hand plus o exactly.
- the same over burst patterns drawn by hypothesis.
"""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_control_handback import PARAMS, V

from teleweld.control import (
    Footswitch,
    HandoverController,
    HoldRequest,
    hand_velocity,
    rejoin_weight,
)

T = 0.004
SETTLE = 10  # live cycles measured before the blend
LONGEST = 500  # the longest blend (2 s)
START = np.array([445.0, 0.0, 890.0, 180.0, 0.0, 180.0])
DATA = Path(__file__).parent / "data" / "startup_hand.npz"


def run(start, hands):
    """Step a fresh controller through ``hands`` (rows of NaN: no live pose)."""
    controller = HandoverController(start)
    commands = [
        controller.step(None if np.isnan(h[0]) else np.array([*h[:3], *start[3:]])) for h in hands
    ]
    return commands, np.array([c.pose for c in commands])


def blend_start(hands):
    """k₀: the last command before the blend (the last lost row + the settle cycles)."""
    lost = np.flatnonzero(np.isnan(hands[:, 0]))
    return int(lost.max()) + SETTLE


def test_the_weight_stays_in_0_1_rises_and_starts_with_two_zero_steps():
    for fast, slow in ((25, 100), (46, 184), (125, 500), (125, 498)):
        w = rejoin_weight(fast, slow)
        assert w.shape == (slow + 1,) and w[0] == w[1] == 0.0 and w[-1] == 1.0
        assert np.all(np.diff(w) >= 0.0) and w.min() >= 0.0 and w.max() <= 1.0


def test_the_loaded_machine_start_keeps_the_command_between_the_robot_and_the_hand():
    data = np.load(DATA)
    start, hands = data["start"], data["hands"]
    commands, c = run(start, hands)
    k0 = blend_start(hands)
    np.testing.assert_array_equal(c[: k0 + 2], np.tile(start, (k0 + 2, 1)))  # W(0) = W(1) = 0
    window = slice(k0, k0 + 75)  # 0.3 s of the blend (main clamped 17 cycles of it)
    assert not any(cmd.limited for cmd in commands[window])
    moved = c[window, :3] - c[k0, :3]
    hand = hands[window] - hands[k0]
    assert np.all(moved >= np.minimum(hand, 0.0) - 1e-9)
    assert np.all(moved <= np.maximum(hand, 0.0) + 1e-9)
    # the figures of the report: z never below the hand's own least since the blend's start
    # (−0.5 mm; the command went to −13 mm on main)
    assert (c[k0:, 2] - c[k0, 2]).min() >= (hands[k0:, 2] - hands[k0, 2]).min() - 1e-9 > -0.6


def bursty_hand(bursts, velocity, cycles, lost):
    """The latest arrived frame of a hand at x(t) = x₀ + v·t (frames every 4 ms).

    ``bursts[k % len]`` frames of the queue arrive in cycle k (0: a gap); cycles in
    ``lost`` (a range) have no pose, the frames of those cycles are dropped, and before the
    first arrival there is none either. Returns the poses (NaN: none), the true positions
    and the age of each pose (s).
    """
    x0 = np.array([150.0, 10.0, 50.0])
    poses = np.full((cycles, 3), np.nan)
    truth = x0 + np.outer(np.arange(cycles) * T, velocity)
    ages = np.zeros(cycles)
    queue: list[int] = []
    latest = None
    for k in range(cycles):
        queue.append(k)  # the frame taken in cycle k
        if k in lost:
            queue.clear()
            latest = None
            continue
        n = min(bursts[k % len(bursts)], len(queue))
        if n:
            latest = queue[n - 1]
            del queue[:n]
        if latest is not None:
            poses[k] = truth[latest]
            ages[k] = (k - latest) * T
    return poses, truth, ages


def check_rejoin(bursts, velocity, lost, cycles):
    hands, truth, ages = bursty_hand(bursts, velocity, cycles, lost)
    lost_rows = np.flatnonzero(np.isnan(hands[:, 0]))
    if lost_rows.max() + SETTLE + LONGEST + 20 >= cycles:
        return None  # the first frame came too late to see the whole blend
    commands, c = run(START, hands)
    k0 = blend_start(hands)
    after = slice(k0, cycles)
    assert not any(cmd.limited for cmd in commands)
    np.testing.assert_array_equal(c[k0 + 1], c[k0])  # the first step is the robot's own: 0
    offset = c[k0, :3] - hands[k0]
    jitter = ages[after].max()
    for i in range(3):
        s, speed = np.sign(velocity[i]), abs(velocity[i])
        moved = s * (c[after, i] - c[k0, i])
        assert moved.min() >= -speed * jitter - 1e-9  # never against v beyond its jitter
        ahead = s * (c[after, i] - truth[after, i] - offset[i])
        assert ahead.max() <= 1e-9  # never ahead of the true hand plus the offset
    end = k0 + LONGEST
    np.testing.assert_allclose(c[end:, :3], hands[end:] + offset, atol=1e-9)
    return float((np.sign(velocity) * (c[after, :3] - c[k0, :3])).min())


def seeded_bursts(seed, n=400):
    """Gaps (40 %) and bursts of 1-8 frames, seeded."""
    rng = np.random.default_rng(seed)
    return [0 if rng.random() < 0.4 else int(rng.integers(1, 9)) for _ in range(n)]


def test_a_start_up_with_frames_in_bursts_never_moves_against_the_hand():
    velocity = np.array([6.0, -4.0, 3.0])  # mm/s, a welding travel
    for seed in range(5):
        assert check_rejoin(seeded_bursts(seed), velocity, range(0, 20), 900) is not None


def test_a_return_after_a_loss_with_frames_in_bursts_never_moves_against_the_hand():
    velocity = np.array([-8.0, 2.0, -5.0])
    for seed in range(5):
        assert check_rejoin(seeded_bursts(seed), velocity, range(600, 725), 1400) is not None


@settings(deadline=None, max_examples=40)
@given(
    bursts=st.lists(st.integers(0, 8), min_size=8, max_size=120).filter(lambda b: sum(b) > 0),
    speed=st.floats(1.0, 10.0),
    azimuth=st.floats(-np.pi, np.pi),
    elevation=st.floats(-1.2, 1.2),
    returning=st.booleans(),
)
def test_any_burst_pattern_keeps_the_command_between_the_robot_and_the_hand(
    bursts, speed, azimuth, elevation, returning
):
    direction = np.array(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ]
    )
    lost = range(400, 480) if returning else range(0, 12)
    check_rejoin(bursts, speed * direction, lost, 1100)


def test_a_release_in_the_cycle_the_hand_comes_back_takes_the_offset_from_that_hand():
    # Lost 0.4 s, held meanwhile, released in the very cycle the hand is back: the offset
    # is the robot against this cycle's hand (the last live one is 0.4 s stale, V·0.4 s
    # behind), so every step keeps the hold's a·T² and the limiter never acts (on main
    # the stale offset was a 4 mm jump, clamped for 17 cycles).
    start = np.array([100.0, 20.0, -30.0, 2.0, 10.0, -5.0])
    lose, hold, back = 1000, 1010, 1100
    controller = HandoverController(start, PARAMS)
    commands, hands = [], []
    for i in range(1, back + 700):
        hand = start.copy()
        hand[:3] += np.array([50.0, 0.0, 0.0]) + V * i * T
        events = [HoldRequest(0.0)] if i == hold else []
        events += [Footswitch(0.0)] if i == back else []
        commands.append(controller.step(None if lose <= i < back else hand, events))
        hands.append(hand)
    c, h = np.array([cmd.pose for cmd in commands]), np.array(hands)
    change = np.linalg.norm(np.diff(c[:, :3], 2, axis=0), axis=1)
    assert change.max() <= PARAMS.hold_deceleration_mm_s2 * T * T * (1 + 1e-9)
    assert not any(cmd.limited for cmd in commands)
    offset = c[back - 2, :3] - h[back - 1, :3]  # the robot at rest, the hand come back
    np.testing.assert_allclose(c[-1, :3] - h[-1, :3], offset, atol=1e-9)


def test_the_hands_velocity_is_the_least_squares_lines_slope():
    rng = np.random.default_rng(3)
    hands = np.cumsum(rng.normal(0.2, 0.5, size=(12, 6)), axis=0)
    expected = [np.polyfit(np.arange(12.0), hands[:, i], 1)[0] for i in range(6)]
    np.testing.assert_allclose(hand_velocity(hands), expected, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="at least 2 poses"):
        hand_velocity(hands[:1])
