"""Correction limits: the Cartesian offset sent to the robot never leaves a safe box.

The robot has its own correction limit (KUKA's RSI examples cap the total offset at
±5 mm and ±5 deg per axis) and caps silently. teleweld does not rely on that: every reply
goes through a :class:`CorrectionLimiter` that clamps the total offset per axis, limits the
change per cycle (4 ms) per axis, and holds the last value when a command is not finite.

The limiter works on the wire's fixed-point grid (``10**-precision`` mm or deg), in
integers, so what is formatted into the reply obeys the limits exactly: no rounding in
the formatting can push a value past a limit.

**The ramp.** The per-axis step limit alone lets the offset jump from the weld's speed to
the full step in one cycle: after late or lost replies (:meth:`CorrectionLimiter.keep_unconfirmed`)
the offset falls behind the cell's command, and it used to catch up at the full step per
axis per cycle (250 mm/s per axis at 1 mm per 4 ms, a change of speed of up to 1 mm per
cycle², some 60 m/s²). An optional :class:`CorrectionRamp` bounds the sent offsets'
speed and change of speed as the cell's own motion limits do (the norm of the X Y Z step
and of its change; each angle's step and change): a command that obeys the ramp is
passed through exactly; after a backlog (or a command that jumps) the offset accelerates
within the change limit, cruises within the speed limit and brakes so that it rejoins the
command, using the discrete time-optimal braking law of :func:`braking_step` with the
command's own step as feed-forward. The rules above stay on top and win: the total limit
(the ramp brakes in time for it), the step limit, the unconfirmed rule and non-finite
commands (with a ramp such an axis is brought to rest within the ramp, never stopped dead,
and is never sent as anything but a finite number). Under the unconfirmed rule the ramp
goes on from the step actually sent, so the first offset the robot gets after lost
replies may still be up to one step from where it stood (it stood still meanwhile). With
``restart_from_rest`` the unconfirmed rule is tighter: the next offset stays within one
change of the ramp of each offset the robot may hold (per axis; X Y Z at the norm's change
over sqrt(3)), or, where they lie farther apart than two such changes, at their middle,
and the ramp starts again from rest; the first offset after lost replies is then at most
one change of the ramp, or half the step the robot did not take, from where it stood.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "AXES",
    "CorrectionLimiter",
    "CorrectionLimits",
    "CorrectionRamp",
    "LimitedCorrection",
    "braking_step",
]

AXES: tuple[str, ...] = ("X", "Y", "Z", "A", "B", "C")
"""The correction axes: X, Y, Z in mm, A, B, C in deg."""


def _six(values: float | Sequence[float], name: str) -> tuple[float, ...]:
    if isinstance(values, int | float):
        values = (float(values),) * 6
    result = tuple(float(v) for v in values)
    if len(result) != 6:
        raise ValueError(f"{name} must have 6 values (X Y Z A B C), got {len(result)}")
    for axis, value in zip(AXES, result, strict=True):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} for {axis} must be finite and > 0, got {value}")
    return result


@dataclass(frozen=True)
class CorrectionLimits:
    """Per-axis limits on the correction, X Y Z in mm and A B C in deg.

    Parameters
    ----------
    total : float or sequence of 6 floats
        Largest absolute total offset from the start pose, per axis. Default 5 (KUKA's
        example limit of ±5 mm / ±5 deg).
    step : float or sequence of 6 floats
        Largest change of the offset from one cycle to the next, per axis. Default 1
        (1 mm or 1 deg per 4 ms cycle, i.e. 250 mm/s).
    """

    total: tuple[float, ...] = (5.0,) * 6
    step: tuple[float, ...] = (1.0,) * 6

    def __init__(
        self, total: float | Sequence[float] = 5.0, step: float | Sequence[float] = 1.0
    ) -> None:
        object.__setattr__(self, "total", _six(total, "total"))
        object.__setattr__(self, "step", _six(step, "step"))


def _three(values: float | Sequence[float], name: str) -> tuple[float, float, float]:
    if isinstance(values, int | float):
        values = (float(values),) * 3
    result = tuple(float(v) for v in values)
    if len(result) != 3:
        raise ValueError(f"{name} must have 3 values (A B C), got {len(result)}")
    for axis, value in zip("ABC", result, strict=True):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{name} for {axis} must be finite and > 0, got {value}")
    return result[0], result[1], result[2]


def _positive(value: float, name: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return value


@dataclass(frozen=True)
class CorrectionRamp:
    """Speed and change-of-speed limits of the sent offsets, per cycle.

    The units are per cycle of the robot (the limiter knows no time): a step is the change
    of the offset from one cycle to the next, its change the second difference.

    Parameters
    ----------
    speed : float
        Largest norm of the X Y Z step (mm per cycle).
    change : float
        Largest norm of the change of the X Y Z step (mm per cycle²).
    angle_speed : float or sequence of 3 floats
        Largest step of each angle A B C (deg per cycle).
    angle_change : float or sequence of 3 floats
        Largest change of the step of each angle (deg per cycle²).
    restart_from_rest : bool
        Also tighten the unconfirmed rule (:meth:`CorrectionLimiter.keep_unconfirmed`): a
        robot whose replies are lost stands still, so keep the next offset within one
        change of the ramp of every offset it may hold (or at their middle) and restart
        the ramp from rest. Default False: the unconfirmed rule as without a ramp. On,
        every late reply during motion costs a short catch-up (and a correction-limit
        alarm in the service), which is why the service leaves it off.

    Examples
    --------
    >>> ramp = CorrectionRamp.per_second(250.0, 20000.0, 90.0, 5000.0, cycle_time=0.004)
    >>> round(ramp.speed, 9), round(ramp.change, 9)
    (1.0, 0.32)
    """

    speed: float
    change: float
    angle_speed: tuple[float, float, float]
    angle_change: tuple[float, float, float]
    restart_from_rest: bool = False

    def __init__(
        self,
        speed: float,
        change: float,
        angle_speed: float | Sequence[float],
        angle_change: float | Sequence[float],
        *,
        restart_from_rest: bool = False,
    ) -> None:
        object.__setattr__(self, "restart_from_rest", bool(restart_from_rest))
        object.__setattr__(self, "speed", _positive(speed, "speed"))
        object.__setattr__(self, "change", _positive(change, "change"))
        object.__setattr__(self, "angle_speed", _three(angle_speed, "angle_speed"))
        object.__setattr__(self, "angle_change", _three(angle_change, "angle_change"))

    @classmethod
    def per_second(
        cls,
        speed_mm_s: float,
        acceleration_mm_s2: float,
        angular_speed_deg_s: float | Sequence[float],
        angular_acceleration_deg_s2: float | Sequence[float],
        cycle_time: float,
        *,
        restart_from_rest: bool = False,
    ) -> CorrectionRamp:
        """The ramp of motion limits given per second, for a cycle of ``cycle_time`` s.

        A speed ``v`` is ``v·T`` per cycle, an acceleration ``a`` is ``a·T²`` per cycle²
        (the second difference of positions sampled every ``T``).

        Parameters
        ----------
        speed_mm_s : float
            Largest X Y Z speed (norm, mm/s), e.g. ``MotionLimits.max_speed_mm_s``.
        acceleration_mm_s2 : float
            Largest X Y Z acceleration (norm, mm/s²).
        angular_speed_deg_s : float or sequence of 3 floats
            Largest speed of each angle (deg/s).
        angular_acceleration_deg_s2 : float or sequence of 3 floats
            Largest acceleration of each angle (deg/s²).
        cycle_time : float
            The robot's cycle (s).
        restart_from_rest : bool
            See the class.

        Returns
        -------
        CorrectionRamp
        """
        t = _positive(cycle_time, "cycle_time")
        angle_speed = _three(angular_speed_deg_s, "angular_speed_deg_s")
        angle_change = _three(angular_acceleration_deg_s2, "angular_acceleration_deg_s2")
        return cls(
            _positive(speed_mm_s, "speed_mm_s") * t,
            _positive(acceleration_mm_s2, "acceleration_mm_s2") * t * t,
            tuple(v * t for v in angle_speed),
            tuple(v * t * t for v in angle_change),
            restart_from_rest=restart_from_rest,
        )


def braking_step(distance: float, change: float) -> float:
    """The largest step toward a standing target from which the offset can still stop on it.

    Steps may shrink by at most ``change`` per cycle and the last one must be at most
    ``change`` (the one after it is zero). From a step ``s`` the shortest stop covers
    ``s + (s - A) + (s - 2A) + ...`` (the positive terms); this is the inverse of that
    sum: with ``m = floor(sqrt(1/4 + 2d/A) - 1/2)``, ``s = d/(m + 1) + A·m/2``. It is the
    discrete form of ``sqrt(2·A·d)`` and exactly self-consistent: after a step ``s`` from
    ``d`` the next allowed step is ``s - A``, so braking on it never overshoots; below
    ``A`` it is ``d`` itself (a deadbeat finish).

    Parameters
    ----------
    distance : float
        Distance to the target (>= 0; any unit).
    change : float
        Largest change of the step per cycle (> 0; the same unit).

    Returns
    -------
    float
        The step (0 for ``distance <= 0``).

    Examples
    --------
    >>> braking_step(6.0, 1.0)  # 3 + 2 + 1
    3.0
    >>> braking_step(0.5, 1.0)
    0.5
    """
    if distance <= 0.0:
        return 0.0
    m = math.floor(math.sqrt(0.25 + 2.0 * distance / change) - 0.5)
    return distance / (m + 1) + change * m / 2.0


@dataclass(frozen=True)
class LimitedCorrection:
    """What the limiter let through in one cycle.

    Attributes
    ----------
    offset : tuple of 6 floats
        The total offset to send, X Y Z (mm) A B C (deg), on the wire's fixed-point grid.
    steps : tuple of 6 ints
        The same offset in units of the grid (``offset[i] == steps[i] / 10**precision``).
    clamped_total : bool
        Some axis was cut to the total limit.
    clamped_step : bool
        Some axis was cut to the per-cycle step limit.
    held : bool
        Some axis had a non-finite command (NaN or inf) and kept its last value (with a
        ramp: was brought to rest within it).
    ramped : bool
        Some axis's offset differs from its (total-limited) command because of the
        :class:`CorrectionRamp` (catching up, or braking); always False without a ramp.
    """

    offset: tuple[float, ...]
    steps: tuple[int, ...]
    clamped_total: bool
    clamped_step: bool
    held: bool
    ramped: bool = False

    @property
    def clamped(self) -> bool:
        """True if the command was changed in any way."""
        return self.clamped_total or self.clamped_step or self.held or self.ramped


class CorrectionLimiter:
    """Clamp the commanded total offset to the limits, cycle by cycle.

    Each call to :meth:`limit` takes the wanted total offset from the start pose and
    returns the offset to send: per axis, a non-finite value keeps the last offset; a
    finite one is clamped to ``±total``, then the change from the last offset is clamped
    to ``±step``. The result never leaves either limit, whatever the sequence of commands.

    With a :class:`CorrectionRamp` the limiter first chooses the step toward the command
    within the ramp (see :meth:`limit`), then applies the rules above to the result.

    Parameters
    ----------
    limits : CorrectionLimits, optional
        The limits; default :class:`CorrectionLimits` ().
    ramp : CorrectionRamp, optional
        Speed and change-of-speed limits of the sent offsets (default none: the rules
        above only, as before the ramp existed).
    precision : int
        Digits after the decimal point on the wire (1 to 9); offsets are multiples of
        ``10**-precision``. Default 4 (0.1 µm, 0.0001 deg).
    initial : sequence of 6 floats, optional
        The offset the robot starts from (default zeros); must be within the total limit.

    Examples
    --------
    >>> limiter = CorrectionLimiter(CorrectionLimits(total=5.0, step=1.0))
    >>> limiter.limit([3.0, 0, 0, 0, 0, float("nan")]).offset
    (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    """

    def __init__(
        self,
        limits: CorrectionLimits | None = None,
        ramp: CorrectionRamp | None = None,
        *,
        precision: int = 4,
        initial: Sequence[float] | None = None,
    ) -> None:
        if not isinstance(precision, int) or not 1 <= precision <= 9:
            raise ValueError(f"precision must be an integer 1..9, got {precision!r}")
        self.limits = limits if limits is not None else CorrectionLimits()
        self.precision = precision
        self._scale = 10**precision
        self._total = tuple(self._floor_steps(v) for v in self.limits.total)
        self._step = tuple(self._floor_steps(v) for v in self.limits.step)
        for axis, steps in zip(AXES, self._step, strict=True):
            if steps < 1:
                raise ValueError(
                    f"step limit for {axis} is below the wire resolution 1e-{precision}; "
                    "raise the step limit or the precision"
                )
        self.ramp = ramp
        if ramp is not None:
            scale = self._scale
            self._speed = ramp.speed * scale
            self._change = ramp.change * scale
            # braking for the total limit, per axis: sqrt(3) axes braking at once stay
            # within the X Y Z change norm
            self._wall = ramp.change * scale / math.sqrt(3.0)
            self._angle_speed = tuple(v * scale for v in ramp.angle_speed)
            self._angle_change = tuple(v * scale for v in ramp.angle_change)
            # after lost replies the robot stands still: the first offset it may get
            # should be one change from rest (per axis: X Y Z at the norm over sqrt(3))
            self._resume = (math.floor(self._wall),) * 3 + tuple(
                math.floor(v) for v in self._angle_change
            )
        self._offset = [0] * 6
        self._low = [0] * 6
        self._high = [0] * 6
        self._unconfirmed = False
        self._velocity = [0] * 6  # the last step sent (grid units)
        self._command = [0] * 6  # the last total-limited command (grid units)
        self.reset(initial)

    def _floor_steps(self, value: float) -> int:
        steps = math.floor(value * self._scale)
        while steps / self._scale > value:  # guard against value * scale rounding up
            steps -= 1
        return steps

    def reset(self, initial: Sequence[float] | None = None) -> None:
        """Start again from ``initial`` (default zeros), at rest for the ramp.

        Parameters
        ----------
        initial : sequence of 6 floats, optional
            The offset to start from; each axis within its total limit.
        """
        values = [0.0] * 6 if initial is None else [float(v) for v in initial]
        if len(values) != 6:
            raise ValueError(f"initial must have 6 values (X Y Z A B C), got {len(values)}")
        steps = []
        for axis, value, bound in zip(AXES, values, self._total, strict=True):
            n = round(value * self._scale) if math.isfinite(value) else None
            if n is None or abs(n) > bound:
                raise ValueError(
                    f"initial offset for {axis} must be finite and within "
                    f"±{bound / self._scale:g}, got {value}"
                )
            steps.append(n)
        self._offset = steps
        self._low, self._high = list(steps), list(steps)
        self._unconfirmed = False
        self._velocity = [0] * 6
        self._command = list(steps)

    def keep_unconfirmed(self) -> None:
        """The robot may not have applied the last offset(s): limit the next one against all.

        Call before :meth:`limit` when the robot reports (or the link knows) that its last
        reply was late or lost: the robot then still holds an earlier offset, and a step
        limited only against the last one sent could be two steps at once. The next offset
        is kept within ``±step`` of every offset sent since the last confirmed one (an
        interval that is never empty: each offset sent obeyed the same rule). Without this
        call, :meth:`limit` takes the previous offset as the one the robot holds. With a
        ramp whose ``restart_from_rest`` is set, the next offset is also kept within one
        change of the ramp of each of those (per axis), or at their middle where that is
        impossible, and the ramp restarts from rest: the robot, which stood still,
        restarts with at most that jump.
        """
        self._unconfirmed = True

    @property
    def offset(self) -> tuple[float, ...]:
        """The last offset let through, X Y Z (mm) A B C (deg)."""
        return tuple(n / self._scale for n in self._offset)

    @property
    def offset_steps(self) -> tuple[int, ...]:
        """The last offset let through in grid units (:attr:`offset` times ``10**precision``)."""
        return tuple(self._offset)

    @property
    def step_units(self) -> tuple[int, ...]:
        """The per-cycle step limit per axis in grid units (floored onto the grid)."""
        return self._step

    def replace_last(self, steps: Sequence[int]) -> None:
        """The offset sent was ``steps`` (grid units), not the last one let through.

        For a rule on top of the limiter that changed the reply (the robot's clock,
        :class:`~teleweld.robot.IpocStepGuard`): the next cycle is limited against what
        was sent; the offsets the robot may still hold (:meth:`keep_unconfirmed`) include
        it, and a changed axis restarts the ramp from rest (its last step is unknown).

        Parameters
        ----------
        steps : sequence of 6 ints
            The offset sent, each axis within the total limit.
        """
        new = [int(n) for n in steps]
        if len(new) != 6:
            raise ValueError(f"steps must have 6 values (X Y Z A B C), got {len(new)}")
        for i in range(6):
            if abs(new[i]) > self._total[i]:
                raise ValueError(
                    f"offset for {AXES[i]} beyond the total limit: {new[i] / self._scale}"
                )
            if new[i] != self._offset[i]:
                self._velocity[i] = 0
            self._low[i] = min(self._low[i], new[i])
            self._high[i] = max(self._high[i], new[i])
        self._offset = new

    def limit(self, command: Sequence[float]) -> LimitedCorrection:
        """Limit one cycle's command.

        Parameters
        ----------
        command : sequence of 6 floats
            Wanted total offset from the start pose, X Y Z (mm) A B C (deg). NaN or inf on
            an axis keeps that axis's last offset.

        Returns
        -------
        LimitedCorrection
            The offset to send and what was changed.

        Notes
        -----
        With a ramp, the command ``c`` (total-limited) is followed with the feed-forward
        ``u = c - c_prev`` (the command's own step, at most the ramp's speed) plus a step
        toward the remaining gap ``e = c_prev - offset`` of :func:`braking_step` (``e``,
        its norm for X Y Z), then kept within the change limit of the last step sent,
        within the speed limit, within the per-axis step and within braking distance of
        the total limit (per axis, at the X Y Z change over sqrt(3)). A command that obeys
        the ramp has ``e = 0`` and its step ``u`` passes unchanged, so it is sent exactly.
        The step is then rounded to the grid and the per-axis rules apply as without a
        ramp (they win; under :meth:`keep_unconfirmed` they may cut the ramp's step, and
        with ``restart_from_rest`` that rule is tighter: see :meth:`keep_unconfirmed`).
        The ramp's limits carry a slack of a few grid units for the rounding: what it
        sends obeys the ramp within 3 grid units of speed and 5 of change.
        """
        if len(command) != 6:
            raise ValueError(f"command must have 6 values (X Y Z A B C), got {len(command)}")
        if self.ramp is not None:
            return self._limit_ramped(command)
        scale = self._scale
        offset = self._offset
        if self._unconfirmed:
            low, high = self._low, self._high
        else:
            low, high = offset, offset
        targets, held_axes, clamped_total = self._targets(command)
        clamped_step = False
        new = [0] * 6
        new_low = [0] * 6
        new_high = [0] * 6
        for i in range(6):
            lo, hi = low[i], high[i]
            target = targets[i]
            if not held_axes[i]:  # a held axis keeps its last offset
                target, cut = self._within_step(i, target, lo, hi)
                clamped_step = clamped_step or cut
            new[i] = target
            # what the robot may hold at the next cycle: the last confirmed offset (the
            # previous one, unless the caller said otherwise) or any offset sent since
            new_low[i] = lo if lo < target else target
            new_high[i] = hi if hi > target else target
        self._low, self._high = new_low, new_high
        self._unconfirmed = False
        self._offset = new
        return LimitedCorrection(
            offset=tuple(n / scale for n in new),
            steps=tuple(new),
            clamped_total=clamped_total,
            clamped_step=clamped_step,
            held=any(held_axes),
        )

    def _within_step(self, i: int, target: int, lo: int, hi: int) -> tuple[int, bool]:
        """``target`` on axis ``i`` kept within one step of every offset in ``lo``..``hi``.

        ``hi - lo`` never exceeds the step (each offset sent obeyed this rule), so the
        interval is never empty. Returns the target and whether it was cut.
        """
        step = self._step[i]
        if target - lo > step:
            return lo + step, True
        if hi - target > step:
            return hi - step, True
        return target, False

    def _targets(self, command: Sequence[float]) -> tuple[list[int], list[bool], bool]:
        """Per axis: the total-limited command on the grid, whether it was held, clamped."""
        scale = self._scale
        targets = [0] * 6
        held = [False] * 6
        clamped_total = False
        for i in range(6):
            value = command[i]
            if value != value or value in (math.inf, -math.inf):  # NaN or inf
                held[i] = True
                targets[i] = self._offset[i]
                continue
            bound = self._total[i]
            target = round(min(max(value * scale, -bound - 1.0), bound + 1.0))
            if target > bound:
                target, clamped_total = bound, True
            elif target < -bound:
                target, clamped_total = -bound, True
            targets[i] = target
        return targets, held, clamped_total

    def _limit_ramped(self, command: Sequence[float]) -> LimitedCorrection:
        """:meth:`limit` with the ramp: its step, then the per-axis rules on top."""
        scale = self._scale
        offset = self._offset
        if self._unconfirmed:
            low, high = self._low, self._high
        else:
            low, high = offset, offset
        restart = self._unconfirmed and self.ramp is not None and self.ramp.restart_from_rest
        targets, held, clamped_total = self._targets(command)
        steps = self._ramp_steps(targets, held)
        ramped = clamped_step = False
        new = [0] * 6
        new_low = [0] * 6
        new_high = [0] * 6
        velocity = [0] * 6
        for i in range(6):
            target = offset[i] + round(steps[i])
            if target != targets[i] and not held[i]:
                ramped = True
            bound = self._total[i]
            if target > bound:  # not reached: the ramp brakes for the total limit
                target, clamped_total = bound, True
            elif target < -bound:
                target, clamped_total = -bound, True
            lo, hi = low[i], high[i]
            moving = True
            if restart:  # the robot stands still at one of lo..hi: restart from rest
                reach = self._resume[i]
                if hi - lo > 2 * reach:  # nothing within reach of all: the least jump
                    target, moving = (lo + hi) // 2, False
                elif target > lo + reach:
                    target, moving = lo + reach, False
                elif target < hi - reach:
                    target, moving = hi - reach, False
                clamped_step = clamped_step or not moving
            target, cut = self._within_step(i, target, lo, hi)
            clamped_step = clamped_step or cut
            new[i] = target
            new_low[i] = lo if lo < target else target
            new_high[i] = hi if hi > target else target
            velocity[i] = target - offset[i] if moving else 0
        self._low, self._high = new_low, new_high
        self._unconfirmed = False
        self._velocity = velocity
        self._command = [n if h else t for n, t, h in zip(new, targets, held, strict=True)]
        self._offset = new
        return LimitedCorrection(
            offset=tuple(n / scale for n in new),
            steps=tuple(new),
            clamped_total=clamped_total,
            clamped_step=clamped_step,
            held=any(held),
            ramped=ramped,
        )

    def _ramp_steps(self, targets: list[int], held: list[bool]) -> list[float]:
        """The step per axis this cycle (grid units, not yet rounded) within the ramp."""
        p, v, previous = self._offset, self._velocity, self._command
        feed = [0.0] * 6  # the command's own step
        gap = [0.0] * 6  # how far the offset is behind the command's last value
        for i in range(6):
            if not held[i]:  # a held axis: a command standing where the offset is
                feed[i] = float(targets[i] - previous[i])
                gap[i] = float(previous[i] - p[i])
        low = [0.0] * 6
        high = [0.0] * 6
        for i in range(6):
            wall = self._wall if i < 3 else self._angle_change[i - 3]
            bound, step = self._total[i], float(self._step[i])
            high[i] = min(step, braking_step(bound - p[i], wall))
            low[i] = -min(step, braking_step(bound + p[i], wall))
        steps = _xyz_step(feed[:3], gap[:3], v[:3], low[:3], high[:3], self._speed, self._change)
        for i in range(3, 6):
            steps.append(
                _angle_step(
                    feed[i],
                    gap[i],
                    v[i],
                    (low[i], high[i]),
                    self._angle_speed[i - 3],
                    self._angle_change[i - 3],
                )
            )
        return steps


_SPEED_SLACK = 2.0
"""Grid units a command's step may exceed the ramp's speed and still pass (its rounding)."""
_CHANGE_SLACK = 4.0
"""Grid units a command's change of step may exceed the ramp's and still pass (rounding)."""


def _norm(x: Sequence[float]) -> float:
    return math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])


def _reach(start: Sequence[float], direction: Sequence[float], radius: float) -> float:
    """Largest ``t >= 0`` with ``|start + t·direction| <= radius`` (``|start| <= radius``)."""
    a = direction[0] ** 2 + direction[1] ** 2 + direction[2] ** 2
    if a == 0.0:
        return math.inf
    b = start[0] * direction[0] + start[1] * direction[1] + start[2] * direction[2]
    c = start[0] ** 2 + start[1] ** 2 + start[2] ** 2 - radius * radius
    return (-b + math.sqrt(max(0.0, b * b - a * c))) / a


def _xyz_step(
    feed: list[float],
    gap: list[float],
    velocity: Sequence[int],
    low: list[float],
    high: list[float],
    speed: float,
    change: float,
) -> list[float]:
    """The X Y Z step: feed-forward + braking toward the gap, within the norms and the box.

    The wanted step is clipped into the per-axis box (step limit, braking for the total).
    It passes if it keeps the speed and change limits within their grid slack (a command
    that obeys the ramp); otherwise the step goes from a feasible anchor (the last step
    clipped into the box and the speed ball) as far toward the wanted one as the change
    ball around the last step and the speed ball allow (all three sets are convex), with
    the exact limits, or with the slack where the last step leaves no room for them.
    """
    size = _norm(feed)
    if size > speed + _SPEED_SLACK:
        feed = [f * (speed + _SPEED_SLACK) / size for f in feed]
    distance = _norm(gap)
    if distance > 0.0:
        k = braking_step(distance, change) / distance
        wanted = [f + g * k for f, g in zip(feed, gap, strict=True)]
    else:
        wanted = feed
    wanted = [min(max(w, lo), hi) for w, lo, hi in zip(wanted, low, high, strict=True)]
    delta = [w - u for w, u in zip(wanted, velocity, strict=True)]
    if _norm(delta) <= change + _CHANGE_SLACK and _norm(wanted) <= speed + _SPEED_SLACK:
        return wanted
    clipped = [min(max(float(u), lo), hi) for u, lo, hi in zip(velocity, low, high, strict=True)]
    for radius, ball in ((speed, change), (speed + _SPEED_SLACK, change + _CHANGE_SLACK)):
        size = _norm(clipped)
        anchor = [a * radius / size for a in clipped] if size > radius else clipped
        offset = [a - u for a, u in zip(anchor, velocity, strict=True)]
        if _norm(offset) <= ball:
            direction = [w - a for w, a in zip(wanted, anchor, strict=True)]
            t = min(1.0, _reach(offset, direction, ball), _reach(anchor, direction, radius))
            return [a + t * d for a, d in zip(anchor, direction, strict=True)]
    return anchor  # the last step was cut by the safety rules: no better


def _angle_step(
    feed: float,
    gap: float,
    velocity: int,
    box: tuple[float, float],
    speed: float,
    change: float,
) -> float:
    """One angle's step: feed-forward + braking, within its box, speed and change.

    As :func:`_xyz_step` in one dimension: the wanted step passes within the grid slack,
    else it is clamped to the exact limits (or the slack's, or the box nearest the last
    step where the last step leaves no room).
    """
    feed = min(max(feed, -speed - _SPEED_SLACK), speed + _SPEED_SLACK)
    wanted = feed + math.copysign(braking_step(abs(gap), change), gap) if gap else feed
    top, most = speed + _SPEED_SLACK, change + _CHANGE_SLACK
    if max(box[0], -top, velocity - most) <= wanted <= min(box[1], top, velocity + most):
        return wanted
    for top, most in ((speed, change), (speed + _SPEED_SLACK, change + _CHANGE_SLACK)):
        low = max(box[0], -top, velocity - most)
        high = min(box[1], top, velocity + most)
        if low <= high:
            return min(max(wanted, low), high)
    return min(max(float(velocity), box[0]), box[1])  # the last step was cut: no better
