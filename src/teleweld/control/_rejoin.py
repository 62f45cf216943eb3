"""Rejoining the live hand from the robot's own motion: a weighted blend that stays between them.

When the hand's input goes live (at start-up, or back after a loss) or the robot is released
from a hold, the command has been following its own motion a(k): a standstill, or the
constant-deceleration stop (:class:`~teleweld.control.HoldRamp`) still under way. It now
rejoins the hand h(k) plus the offset o = c₀ − h₀ of the instant k = 0 (the last command,
c₀, and the hand of the same cycle, h₀). Per pose component,

c(k) = a(k) + W(k)·(h(k) + o − a(k)) − r·(1 − P(k/D₂)),

with W the weight of the hand-back's catch-up pair (:class:`teleweld.extrapolation.CatchUp`)
over (D₁, D₂): for the pair ε_u that closes a unit first-step gap (ε_u(1) − ε_u(0) = −1, no
position or acceleration gap), W(k) = (k + ε_u(k))/k, W(0) = 0, and W = 1 from D₂ on. r is
an angle's own gap c₀ − h₀ (0 for the position, whose offset stays), closed by the position
quintic P(σ) = 1 − 10σ³ + 15σ⁴ − 6σ⁵.

Why a weight, not the pair added to the hand: the pair ε plans the hand's motion from its
velocity measured at k = 0 (the command is the hand plus ε, and ε cancels the hand's
velocity first). Measured on the few live poses of a jerky input (frames arriving in bursts),
that velocity is off, and ε carries the error into the command: a hand that moved less than
measured (or turned) left the command moving against it (−13 mm against a hand going
+6 mm, replayed from a loaded machine). The weight scales what the hand actually does:
0 ≤ W ≤ 1 and W never decreases (the pair's velocity never overshoots its gap and its
catch-up's never reverses), so on every component the command lies between the robot's own
motion and the hand's, whatever the hand does, at every cycle:

min(0, g(k)) ≤ c(k) − a(k) ≤ max(0, g(k)),  g(k) = h(k) + o − a(k).

From a standstill, c(k) − c₀ = W(k)·(h(k) − h₀): the command never moves against the hand's
displacement since k = 0 and never passes it. For a hand moving on a line (g = E·k) the
command is exactly the catch-up pair's, C2 at both ends (W(0) = W(1) = 0: the first step
is the robot's own; W, W' and W'' reach 1, 0, 0 at D₂), so the duration is chosen as the
pair's for the same gaps (the controller passes the hand-back's own choice; by default
:func:`teleweld.extrapolation.catch_up_from_gaps` for the velocity gap the hand's velocity
over its live poses leaves, a least-squares line), and on such a hand the per-step change
is the pair's, |Δ²c| ≤ |E|·max|ε_u''| (+ |r|·max|P''|/D₂² for an angle's gap, max|P''| =
10/√3). However the hand moves, what the blend adds to the convex mix of the two motions,
Δ²c − (1 − W)·Δ²a − W·Δ²(h + o), is made of W's own steps times the gap and its change; with
D₁ ≥ 25 samples (0.1 s) it is at most 0.0672·|E| per sample² on a line (4.2 m/s² for a hand
at 250 mm/s), far inside the default 20 m/s²: the estimate sizes the duration only.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from teleweld.control._hold import HoldRamp
from teleweld.extrapolation import CatchUp, catch_up_from_gaps

__all__ = ["Rejoin", "hand_velocity", "rejoin_weight"]

_POSITION_PEAK = 10.0 / math.sqrt(3.0)
"""max |P''(σ)| of 1 − 10σ³ + 15σ⁴ − 6σ⁵ on [0, 1] (at σ = (3 ± √3)/6)."""

_RATIO = 4.0
"""D₂/D₁, the hand-back pair's."""


def hand_velocity(hands: np.ndarray) -> np.ndarray:
    """The hand's velocity per sample: the slope of the least-squares line through ``hands``.

    A line, not a parabola: on the few live poses after a gap the parabola's slope at its
    end follows the last burst of frames; the line's weighs every pose alike.

    Parameters
    ----------
    hands : ndarray, shape (N, m), N ≥ 2
        The hand's poses, one per cycle.

    Returns
    -------
    ndarray, shape (m,)
    """
    hands = np.asarray(hands, dtype=float)
    n = hands.shape[0]
    if n < 2:
        raise ValueError(f"the hand's velocity needs at least 2 poses, got {n}")
    k = np.arange(n, dtype=float) - 0.5 * (n - 1)
    return (k @ hands) / float(k @ k)


@functools.lru_cache(maxsize=64)
def rejoin_weight(fast: int, slow: int) -> np.ndarray:
    """W(k), k = 0 … D₂, of the catch-up pair over (D₁, D₂) (see the module docstring).

    Read-only: one array per pair of durations, shared through the cache.
    """
    pair = catch_up_from_gaps(
        0.0, -1.0, 0.0, budget=math.inf, shortest=fast, longest=slow, ratio=slow / fast
    )
    if (pair.fast.duration, pair.slow.duration) != (fast, slow):  # pragma: no cover
        raise AssertionError("the catch-up pair did not keep the durations asked for")
    k = np.arange(1.0, slow + 1.0)
    weight = np.zeros(slow + 1)
    weight[1:] = 1.0 + pair.values(k) / k
    weight[-1] = 1.0
    weight.flags.writeable = False
    return weight


def _durations(
    first_step: float, gap: float, budget: float, shortest: int, longest: int
) -> tuple[int, int]:
    """(D₁, D₂) for one component: the pair's for the velocity gap, longer for a gap r."""
    share = budget if gap == 0.0 else 0.5 * budget
    pair: CatchUp = catch_up_from_gaps(
        0.0, first_step, 0.0, budget=share, shortest=shortest, longest=longest, ratio=_RATIO
    )
    fast, slow = int(pair.fast.duration), int(pair.slow.duration)
    if gap != 0.0:
        need = longest if share <= 0.0 else math.ceil(math.sqrt(_POSITION_PEAK * abs(gap) / share))
        if need > slow:
            fast = min(max(fast, math.ceil(need / _RATIO)), max(shortest, round(longest / _RATIO)))
            slow = max(fast, min(round(_RATIO * fast), longest))
    return fast, slow


class Rejoin:
    """The weighted blend from the robot's own motion onto the hand plus an offset.

    Parameters
    ----------
    command : ndarray, shape (6,)
        c₀, the last command.
    velocity : ndarray, shape (6,)
        The command's velocity (mm/s, deg/s); its own motion continues it at the hold's
        deceleration to a standstill (:class:`HoldRamp`), as it would have without the hand.
    hand : ndarray, shape (6,)
        h₀, the hand of the last command's cycle.
    hand_velocity : ndarray, shape (6,)
        The hand's velocity per sample (:func:`hand_velocity` over its live poses).
    offset : ndarray, shape (6,)
        What the hand keeps added after the blend (the angles' is 0).
    budget : ndarray, shape (6,)
        Largest per-step change the blend itself may add, per component (per sample²).
    deceleration_mm_s2, angular_deceleration_deg_s2 : float
        The robot's own stop (the hold's).
    sample_time : float
        T (s).
    shortest, longest : int
        Shortest D₁ and longest D₂ (samples).
    durations : sequence of 6 (int, int), optional
        (D₁, D₂) per component, e.g. the hand-back pair's for the same gaps; by default the
        pair's for the velocity gap ``hand_velocity`` leaves (half the budget each for it and
        an angle's gap r, which then takes D₂ ≥ √(max|P''|·|r|/(budget/2))).
    """

    def __init__(
        self,
        command: np.ndarray,
        velocity: np.ndarray,
        hand: np.ndarray,
        hand_velocity: np.ndarray,
        offset: np.ndarray,
        budget: np.ndarray,
        *,
        deceleration_mm_s2: float,
        angular_deceleration_deg_s2: float,
        sample_time: float,
        shortest: int,
        longest: int,
        durations: Sequence[tuple[int, int]] | None = None,
    ) -> None:
        self._own = HoldRamp(deceleration_mm_s2, angular_deceleration_deg_s2, sample_time, velocity)
        self._pose = np.array(command, dtype=float)
        joined = self._pose - np.asarray(hand, dtype=float)  # c₀ − h₀: no gap at k = 0
        self._offset = joined
        self.gap = joined - np.asarray(offset, dtype=float)
        """r: the gap the weighted part leaves (0 on the position)."""
        own_step = HoldRamp(
            deceleration_mm_s2, angular_deceleration_deg_s2, sample_time, velocity
        ).target(np.zeros(6))  # a(1) − a(0), the own motion's next step
        first = own_step - np.asarray(hand_velocity, dtype=float)
        budget = np.asarray(budget, dtype=float) * np.ones(6)
        if durations is None:
            durations = [
                _durations(float(first[i]), float(self.gap[i]), float(budget[i]), shortest, longest)
                for i in range(6)
            ]
        self.durations = [(int(fast), int(slow)) for fast, slow in durations]
        """(D₁, D₂) per component."""
        self.weights = [rejoin_weight(fast, slow) for fast, slow in self.durations]
        self.duration = max(slow for _, slow in self.durations)
        self._w = np.zeros(6)
        self._p = np.zeros(6)

    def target_into(self, j: int, hand: np.ndarray, out: np.ndarray) -> None:
        """The command's target at step j ≥ 1 (the hand of that cycle) into ``out``."""
        own = self._own.target(self._pose)
        self._pose[:] = own
        w, p = self._w, self._p
        for i, weight in enumerate(self.weights):
            w[i] = weight[j] if j < weight.size else 1.0
            slow = self.durations[i][1]
            s = min(j / slow, 1.0)
            p[i] = 1.0 - s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
        np.add(hand, self._offset, out=out)
        out -= own
        out *= w
        out += own
        out -= self.gap * (1.0 - p)
