"""The session figure draws the hand where the robot tracked it, not by its first sample.

The demo's session.png showed the hand 1.85 mm beside the command all through tracking
(y): it shifted the hand by command − hand at the first live sample, while the robot takes
its offset as it rejoins the live hand a few cycles later. Truth by construction: a hand in
the box frame, a command that blends from the robot's start onto hand + OFFSET, tracks it
exactly, extrapolates, and tracks again at a new offset.
"""

import numpy as np

from teleweld.session import SessionResult, tracked_hand

DT = 0.004
START = np.array([445.0, 0.0, 700.0, 180.0, 0.0, 180.0])
OFFSET = np.array([294.0, -4.62, 606.7])


def _session() -> SessionResult:
    n = 3000
    t = (np.arange(n) + 1) * DT
    hand = np.zeros((n, 6))
    hand[:, 0] = 150.0
    hand[:, 1] = 2.77 + 5.0 * np.sin(2 * np.pi * t / 1.5)
    hand[:, 2] = 93.0 + 2.0 * t
    hand[:10] = np.nan  # the camera's first frames are not in yet
    command = np.tile(START, (n, 1))
    weight = np.clip((np.arange(n) - 10) / 40.0, 0.0, 1.0)[:, None]  # the rejoin, 40 cycles
    command[10:, :3] = START[:3] + weight[10:] * (hand[10:, :3] + OFFSET - START[:3])
    state = np.array(["tracking"] * n, dtype=object)
    state[1500:2200] = "extrapolating"
    command[1500:2200, :3] = command[1499, :3]  # whatever the model does: not the hand
    command[2200:, :3] = hand[2200:, :3] + OFFSET + [0.0, 3.0, 120.0]  # the new offset
    return SessionResult(
        t=t, command=command, velocity=np.zeros_like(command), state=state, hand=hand
    )


def test_the_drawn_hand_is_the_hand_plus_the_offset_it_was_tracked_at():
    session = _session()
    drawn = tracked_hand(session)
    np.testing.assert_allclose(drawn[10:, :3], session.hand[10:, :3] + OFFSET, atol=1e-9)
    np.testing.assert_allclose(drawn[50:1500, :3], session.command[50:1500, :3], atol=1e-9)
    np.testing.assert_array_equal(drawn[:, 3:], session.hand[:, 3:])  # angles as they are
    assert np.all(np.isnan(drawn[:10]))
    first = session.command[10, :3] - session.hand[10, :3]
    assert abs((first - OFFSET)[1]) > 0.5  # the first sample's offset is not the tracked one


def test_without_a_tracked_hand_nothing_is_shifted():
    session = _session()
    session.hand[:] = np.nan
    assert np.all(np.isnan(tracked_hand(session)))
    session.hand[1600:1700] = 1.0  # a hand only while extrapolating
    np.testing.assert_array_equal(tracked_hand(session)[1600:1700], 1.0)
