"""Weave patterns in the y-z plane: the welder's intended, exactly periodic motion.

Geometry
--------
The travel direction is an angle ``direction_deg`` in the y-z plane, measured from +z towards
+y: the travel axis is ``d = (sin φ, cos φ)`` and the weave (lateral) axis is
``n = (cos φ, -sin φ)`` (both as ``(y, z)``). The default ``φ = 0`` travels along +z and
weaves along y.

A pattern at time ``t`` is ``travel_velocity * t + position(2π t / period_s)``: a centre point
moving at constant velocity plus a periodic figure ``u(θ) n + v(θ) d``, ``u`` lateral and ``v``
along the travel axis. Every figure is an analytic (C-infinity, so certainly C2) function of
the phase θ with zero mean over a period, so the mean velocity is exactly the travel velocity:

* ``line``: ``u = v = 0``.
* ``zigzag``: ``u = W/2 · arcsin(ρ sin θ) / arcsin ρ`` with ρ = 0.95, a triangle wave with
  rounded turns; ``v = 0``.
* ``christmas-tree``: ``u = W/2 · tanh(κ sin θ) / tanh κ`` with κ = 2, a weave that dwells at
  each side wall, and ``v = D/2 · sin 2θ``, a back-step along the travel axis during each dwell
  (twice per period, so the travel axis carries the second harmonic; its RMS is D/(2√2)).
* ``crescent``: ``u = W/2 · sin θ``, ``v = D/2 · cos 2θ``: every pass is the parabolic arc
  ``v = D/2 · (1 - 8u²/W²)``, bulging forward by D (centre ahead of the side walls).
* ``circle``: ``u = W/2 · sin θ``, ``v = D/2 · cos θ``: loops (a circle for D = W).

For every kind the lateral peak-to-peak is exactly W (``width_mm``) and the peak-to-peak along
the travel axis is exactly D (``depth_mm``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Literal, get_args

import numpy as np

__all__ = [
    "PATTERNS",
    "PatternKind",
    "WeavePattern",
    "standard_pattern",
    "travel_axis",
    "weave_axis",
]

PatternKind = Literal["line", "zigzag", "christmas-tree", "crescent", "circle"]

PATTERNS: tuple[str, ...] = get_args(PatternKind)
"""Every pattern kind, in order of complexity."""

_ZIGZAG_RHO = 0.95
_TREE_KAPPA = 2.0

_WIDTH_MAX = 150.0
_PERIOD_RANGE = (0.2, 20.0)
_SPEED_MAX = 100.0

_DEFAULT_DEPTH_FACTOR: dict[str, float | None] = {
    "line": 0.0,
    "zigzag": 0.0,
    "christmas-tree": None,  # 4 mm
    "crescent": None,  # 4 mm
    "circle": 1.0,  # depth = width
}
_DEFAULT_DEPTH_MM = 4.0


@dataclass(frozen=True)
class WeavePattern:
    """An exactly periodic weld motion in the y-z plane (no drift, no tremor).

    Parameters
    ----------
    kind : {"line", "zigzag", "christmas-tree", "crescent", "circle"}
        The figure; see the module docstring for each one's formula.
    width_mm : float
        Lateral peak-to-peak in mm, in (0, 150]; must be 0 for ``"line"``.
    period_s : float
        Period in seconds, in [0.2, 20]. A line has no period (:attr:`is_periodic` is
        False) and ignores it.
    travel_speed_mm_s : float
        Speed of the centre point along the travel axis in mm/s, in [0, 100].
    direction_deg : float
        Travel direction in the y-z plane, degrees from +z towards +y (0: along +z).
    depth_mm : float or None
        Peak-to-peak of the periodic part along the travel axis in mm, in [0, 150]:
        the Christmas tree's back-step, the crescent's bulge, the circle's extent along the
        travel axis. None takes the kind's default (4 mm for christmas-tree and crescent,
        ``width_mm`` for circle); must be 0 (or None) for ``"line"`` and ``"zigzag"``.
        After construction it always holds the resolved number, so ``dataclasses.replace``
        keeps it; :func:`standard_pattern` with a new width re-derives it.
    """

    kind: PatternKind
    width_mm: float
    period_s: float
    travel_speed_mm_s: float
    direction_deg: float = 0.0
    depth_mm: float | None = field(default=None)

    def __post_init__(self) -> None:
        if self.kind not in PATTERNS:
            raise ValueError(f"kind must be one of {', '.join(PATTERNS)} (got {self.kind!r})")
        _check_finite("width_mm", self.width_mm)
        if self.kind == "line":
            if self.width_mm != 0:
                raise ValueError(
                    f"width_mm must be 0 for a straight line (got {self.width_mm}); "
                    "choose a weaving kind for a lateral motion"
                )
        elif not 0 < self.width_mm <= _WIDTH_MAX:
            raise ValueError(f"width_mm must be in (0, {_WIDTH_MAX:g}] mm (got {self.width_mm})")
        _check_finite("period_s", self.period_s)
        lo, hi = _PERIOD_RANGE
        if not lo <= self.period_s <= hi:
            raise ValueError(f"period_s must be in [{lo:g}, {hi:g}] s (got {self.period_s})")
        _check_finite("travel_speed_mm_s", self.travel_speed_mm_s)
        if not 0 <= self.travel_speed_mm_s <= _SPEED_MAX:
            raise ValueError(
                f"travel_speed_mm_s must be in [0, {_SPEED_MAX:g}] mm/s "
                f"(got {self.travel_speed_mm_s})"
            )
        _check_finite("direction_deg", self.direction_deg)
        depth = self.depth_mm
        if depth is None:
            factor = _DEFAULT_DEPTH_FACTOR[self.kind]
            depth = _DEFAULT_DEPTH_MM if factor is None else factor * self.width_mm
        else:
            _check_finite("depth_mm", depth)
            if self.kind in ("line", "zigzag") and depth != 0:
                raise ValueError(
                    f"depth_mm must be 0 for {self.kind!r} (got {depth}); a motion along the "
                    "travel axis needs kind 'christmas-tree', 'crescent' or 'circle'"
                )
            if not 0 <= depth <= _WIDTH_MAX:
                raise ValueError(f"depth_mm must be in [0, {_WIDTH_MAX:g}] mm (got {depth})")
        object.__setattr__(self, "depth_mm", float(depth))

    @property
    def is_periodic(self) -> bool:
        """Whether the pattern has a periodic part (every kind but ``"line"``)."""
        return self.kind != "line"

    @property
    def frequency_hz(self) -> float:
        """The weave frequency ``1 / period_s`` in Hz (0 for a line)."""
        return 1.0 / self.period_s if self.is_periodic else 0.0

    @property
    def travel_axis(self) -> np.ndarray:
        """Unit vector ``(y, z)`` of the travel direction: ``(sin φ, cos φ)``."""
        return travel_axis(self.direction_deg)

    @property
    def weave_axis(self) -> np.ndarray:
        """Unit vector ``(y, z)`` of the lateral weave: ``(cos φ, -sin φ)``."""
        return weave_axis(self.direction_deg)

    @property
    def travel_velocity(self) -> np.ndarray:
        """Mean velocity ``(vy, vz)`` in mm/s: ``travel_speed_mm_s * travel_axis``."""
        return self.travel_speed_mm_s * self.travel_axis

    def figure(self, phase: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """The periodic figure in pattern coordinates.

        Parameters
        ----------
        phase : array_like
            Phase θ in radians (period 2π).

        Returns
        -------
        lateral, along : ndarray
            ``u(θ)`` along the weave axis and ``v(θ)`` along the travel axis, in mm,
            shaped like ``phase``.
        """
        theta = np.asarray(phase, dtype=float)
        half_w = 0.5 * self.width_mm
        half_d = 0.5 * float(self.depth_mm)  # type: ignore[arg-type]
        zero = np.zeros_like(theta)
        if self.kind == "line":
            return zero, zero.copy()
        if self.kind == "zigzag":
            lateral = half_w * np.arcsin(_ZIGZAG_RHO * np.sin(theta)) / math.asin(_ZIGZAG_RHO)
            return lateral, zero
        if self.kind == "christmas-tree":
            lateral = half_w * np.tanh(_TREE_KAPPA * np.sin(theta)) / math.tanh(_TREE_KAPPA)
            return lateral, half_d * np.sin(2.0 * theta)
        if self.kind == "crescent":
            return half_w * np.sin(theta), half_d * np.cos(2.0 * theta)
        return half_w * np.sin(theta), half_d * np.cos(theta)  # circle

    def position(self, phase: np.ndarray | float) -> np.ndarray:
        """Position of the torch relative to the travelling centre point.

        Parameters
        ----------
        phase : array_like
            Phase θ in radians; the result is periodic in θ with period 2π.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(y, z)`` offset in mm: ``u(θ) · weave_axis + v(θ) · travel_axis``.
        """
        lateral, along = self.figure(phase)
        return lateral[..., None] * self.weave_axis + along[..., None] * self.travel_axis

    def evaluate(self, t: np.ndarray | float) -> np.ndarray:
        """The pattern at times ``t``, starting at the origin's centre point at t = 0.

        Parameters
        ----------
        t : array_like
            Times in seconds.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(y, z)`` in mm: ``travel_velocity · t + position(2π t / period_s)``.
        """
        t = np.asarray(t, dtype=float)
        phase = 2.0 * math.pi * self.frequency_hz * t
        return t[..., None] * self.travel_velocity + self.position(phase)

    def describe(self) -> str:
        """One line with every parameter, as written into recordings."""
        return (
            f"pattern kind={self.kind} width_mm={self.width_mm:g} period_s={self.period_s:g} "
            f"travel_speed_mm_s={self.travel_speed_mm_s:g} direction_deg={self.direction_deg:g} "
            f"depth_mm={self.depth_mm:g}"
        )


def travel_axis(direction_deg: np.ndarray | float) -> np.ndarray:
    """Unit travel vector(s) ``(y, z) = (sin φ, cos φ)`` for φ in degrees from +z towards +y."""
    phi = np.radians(np.asarray(direction_deg, dtype=float))
    return np.stack([np.sin(phi), np.cos(phi)], axis=-1)


def weave_axis(direction_deg: np.ndarray | float) -> np.ndarray:
    """Unit lateral vector(s) ``(y, z) = (cos φ, -sin φ)`` for φ in degrees from +z to +y."""
    phi = np.radians(np.asarray(direction_deg, dtype=float))
    return np.stack([np.cos(phi), -np.sin(phi)], axis=-1)


_STANDARD: dict[str, dict[str, float]] = {
    "line": {"width_mm": 0.0, "period_s": 1.5, "travel_speed_mm_s": 10.0},
    "zigzag": {"width_mm": 12.0, "period_s": 1.5, "travel_speed_mm_s": 2.0},
    "christmas-tree": {"width_mm": 12.0, "period_s": 1.5, "travel_speed_mm_s": 2.0},
    "crescent": {"width_mm": 12.0, "period_s": 1.5, "travel_speed_mm_s": 2.0},
    "circle": {"width_mm": 10.0, "period_s": 1.5, "travel_speed_mm_s": 2.0},
}


def standard_pattern(kind: str, **overrides: Any) -> WeavePattern:
    """A pattern with typical welding parameters for its kind.

    Defaults: a line at 10 mm/s; weaves 12 mm wide (circle 10 mm) with a 1.5 s period at
    2 mm/s along +z; depth as in :class:`WeavePattern`.

    Parameters
    ----------
    kind : str
        One of :data:`PATTERNS`.
    **overrides
        Any other :class:`WeavePattern` field, replacing the default.

    Returns
    -------
    WeavePattern
        The pattern.
    """
    if kind not in _STANDARD:
        raise ValueError(f"kind must be one of {', '.join(PATTERNS)} (got {kind!r})")
    base = WeavePattern(kind=kind, **_STANDARD[kind])  # type: ignore[arg-type]
    if not overrides:
        return base
    if "depth_mm" not in overrides:
        overrides["depth_mm"] = None  # re-derive the default from the new width
    return replace(base, **overrides)


def _check_finite(name: str, value: float) -> None:
    if not isinstance(value, int | float | np.floating | np.integer) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number (got {value!r})")
