"""Correction limits: the Cartesian offset sent to the robot never leaves a safe box.

The robot has its own correction limit (KUKA's RSI examples cap the total offset at
±5 mm and ±5 deg per axis) and caps silently. teleweld does not rely on that: every reply
goes through a :class:`CorrectionLimiter` that clamps the total offset per axis, limits the
change per cycle (4 ms) per axis, and holds the last value when a command is not finite.

The limiter works on the wire's fixed-point grid (``10**-precision`` mm or deg), in
integers, so what is formatted into the reply obeys the limits exactly: no rounding in
the formatting can push a value past a limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = [
    "AXES",
    "CorrectionLimiter",
    "CorrectionLimits",
    "LimitedCorrection",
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
        Some axis had a non-finite command (NaN or inf) and kept its last value.
    """

    offset: tuple[float, ...]
    steps: tuple[int, ...]
    clamped_total: bool
    clamped_step: bool
    held: bool

    @property
    def clamped(self) -> bool:
        """True if the command was changed in any way."""
        return self.clamped_total or self.clamped_step or self.held


class CorrectionLimiter:
    """Clamp the commanded total offset to the limits, cycle by cycle.

    Each call to :meth:`limit` takes the wanted total offset from the start pose and
    returns the offset to send: per axis, a non-finite value keeps the last offset; a
    finite one is clamped to ``±total``, then the change from the last offset is clamped
    to ``±step``. The result never leaves either limit, whatever the sequence of commands.

    Parameters
    ----------
    limits : CorrectionLimits, optional
        The limits; default :class:`CorrectionLimits` ().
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
        self._offset = [0] * 6
        self._low = [0] * 6
        self._high = [0] * 6
        self._unconfirmed = False
        self.reset(initial)

    def _floor_steps(self, value: float) -> int:
        steps = math.floor(value * self._scale)
        while steps / self._scale > value:  # guard against value * scale rounding up
            steps -= 1
        return steps

    def reset(self, initial: Sequence[float] | None = None) -> None:
        """Start again from ``initial`` (default zeros).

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

    def keep_unconfirmed(self) -> None:
        """The robot may not have applied the last offset(s): limit the next one against all.

        Call before :meth:`limit` when the robot reports (or the link knows) that its last
        reply was late or lost: the robot then still holds an earlier offset, and a step
        limited only against the last one sent could be two steps at once. The next offset
        is kept within ``±step`` of every offset sent since the last confirmed one (an
        interval that is never empty: each offset sent obeyed the same rule). Without this
        call, :meth:`limit` takes the previous offset as the one the robot holds.
        """
        self._unconfirmed = True

    @property
    def offset(self) -> tuple[float, ...]:
        """The last offset let through, X Y Z (mm) A B C (deg)."""
        return tuple(n / self._scale for n in self._offset)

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
        """
        if len(command) != 6:
            raise ValueError(f"command must have 6 values (X Y Z A B C), got {len(command)}")
        scale = self._scale
        offset = self._offset
        if self._unconfirmed:
            low, high = self._low, self._high
        else:
            low, high = offset, offset
        clamped_total = clamped_step = held = False
        new = [0] * 6
        new_low = [0] * 6
        new_high = [0] * 6
        for i in range(6):
            previous = offset[i]
            value = command[i]
            lo, hi = low[i], high[i]
            if value != value or value in (math.inf, -math.inf):  # NaN or inf
                held = True
                target = previous
            else:
                bound = self._total[i]
                target = round(min(max(value * scale, -bound - 1.0), bound + 1.0))
                if target > bound:
                    target, clamped_total = bound, True
                elif target < -bound:
                    target, clamped_total = -bound, True
                step = self._step[i]
                if target - lo > step:
                    target, clamped_step = lo + step, True
                if hi - target > step:
                    target, clamped_step = hi - step, True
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
            held=held,
        )
