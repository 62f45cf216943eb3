"""The fitted extrapolation: one sample in constant time, a horizon vectorised, Eq. (19)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from teleweld.extrapolation._acf import PeriodEstimate
from teleweld.extrapolation._amplitude import AmplitudeCorrection
from teleweld.extrapolation._blend import Blend
from teleweld.extrapolation._linear import LinearFit
from teleweld.extrapolation._spline import PeriodicSpline

__all__ = ["AXES", "AxisExtrapolation", "ExtrapolationModel"]

AXES: tuple[str, ...] = ("x", "y", "z", "a", "b", "c")
"""Pose components in the order of a pose vector."""


@dataclass(frozen=True)
class AxisExtrapolation:
    """The extrapolation of one axis, Eq. (3) for a line and Eq. (19) for a pattern.

    y(k) = π̃1 + π̃2·k·T + g·S(k) + o + ε_k for k samples after activation, with S the
    periodic spline (absent for a line) and ε the blend.

    Attributes
    ----------
    name : str
        Axis name (``"y"``, ``"z"``, …).
    mode : str
        ``"line"`` or ``"pattern"``.
    linear : LinearFit
        The linear direction, Eq. (1)-(2).
    residual_rms_mm : float
        RMS of the residual that decided the mode.
    period : PeriodEstimate or None
        The dominant period (None for a line).
    spline : PeriodicSpline or None
        The periodic shape over one period, phase 0 at the activation sample.
    amplitude : AmplitudeCorrection or None
        Gain and offset, Eq. (17)-(18) (None for a line).
    blend : Blend
        The blending term, Eq. (20).
    support_positions : ndarray or None
        Window indices of the spline's supporting points (for plots).
    """

    name: str
    mode: str
    linear: LinearFit
    residual_rms_mm: float
    period: PeriodEstimate | None = None
    spline: PeriodicSpline | None = None
    amplitude: AmplitudeCorrection | None = None
    blend: Blend = field(default_factory=Blend)
    support_positions: np.ndarray | None = None

    def __post_init__(self) -> None:
        # Plain floats for the constant-time path.
        object.__setattr__(self, "_p1", self.linear.intercept)
        object.__setattr__(self, "_p2", self.linear.slope * self.linear.sample_time)
        gain = self.amplitude.gain if self.amplitude is not None else 1.0
        offset = self.amplitude.offset if self.amplitude is not None else 0.0
        object.__setattr__(self, "_gain", gain)
        object.__setattr__(self, "_offset", offset)

    @property
    def gain(self) -> float:
        """Amplitude gain g (1 for a line)."""
        return self._gain  # type: ignore[attr-defined]

    @property
    def offset_mm(self) -> float:
        """Amplitude offset o in mm (0 for a line)."""
        return self._offset  # type: ignore[attr-defined]

    def value(self, k: float) -> float:
        """The axis k samples after activation, in constant time."""
        y = self._p1 + self._p2 * k  # type: ignore[attr-defined]
        if self.spline is not None:
            y += self._gain * self.spline.value(k) + self._offset  # type: ignore[attr-defined]
        return y + self.blend.value(k)

    def values(self, k: np.ndarray) -> np.ndarray:
        """The axis at many sample indices after activation, vectorised."""
        k = np.asarray(k, dtype=float)
        y = self._p1 + self._p2 * k  # type: ignore[attr-defined]
        if self.spline is not None:
            y = y + self._gain * self.spline(k) + self._offset  # type: ignore[attr-defined]
        return y + self.blend.values(k)

    @property
    def period_s(self) -> float | None:
        """The period continued on this axis (s); None for a line or a held axis."""
        return self.period.period_s if self.period is not None else None

    @property
    def slope_mm_per_s(self) -> float:
        """The travel velocity along this axis (mm/s), π̃2."""
        return self.linear.slope

    def summary(self) -> dict[str, Any]:
        """The axis's fit as plain JSON-ready values."""
        return {
            "mode": self.mode,
            "residual_rms_mm": self.residual_rms_mm,
            "slope_mm_per_s": self.linear.slope,
            "period_s": self.period_s,
            "gain": self.gain,
            "offset_mm": self.offset_mm,
        }


class ExtrapolationModel:
    """A fitted extrapolation of a pose, ready for the 4 ms cycle.

    The extrapolated axes follow their :class:`AxisExtrapolation`; every other pose component
    (by default x and the angles a, b, c) holds its last measured value.

    Parameters
    ----------
    method : str
        Name of the method that fitted it.
    sample_time : float
        Sample time T (s).
    last_pose : array_like, shape (6,)
        The last measured pose (at activation).
    axes : sequence of AxisExtrapolation, or mapping of name to axis
        The extrapolated axes: objects with ``value(k)``, ``values(k)``, ``mode`` and
        ``summary()`` — named by their ``name``, or by the mapping's keys (peer methods).
    info : mapping, optional
        Further method-specific facts for the summary (e.g. a confidence).
    held_axes : sequence of AxisExtrapolation, optional
        Held components that still carry a blend (constant value plus a decaying term that
        stops their last motion smoothly); the others hold exactly.
    fit_s : float, optional
        Wall time of the fit (s), measured by the fitter that builds the model.
    """

    def __init__(
        self,
        method: str,
        sample_time: float,
        last_pose: np.ndarray,
        axes: Sequence[AxisExtrapolation] | Mapping[str, Any],
        info: Mapping[str, Any] | None = None,
        held_axes: Sequence[AxisExtrapolation] = (),
        fit_s: float | None = None,
    ) -> None:
        self.method = method
        self.fit_s = None if fit_s is None else float(fit_s)
        self.sample_time = float(sample_time)
        self.last_pose = np.array(last_pose, dtype=float)
        if self.last_pose.shape != (len(AXES),):
            raise ValueError(f"last_pose must have shape (6,), got {self.last_pose.shape}")
        if isinstance(axes, Mapping):
            named = list(axes.items())
        else:
            named = [(axis.name, axis) for axis in axes]
        self.axes = tuple(axis for _, axis in named)
        self._named = named
        self.info = dict(info or {})
        self.held_axes = tuple(held_axes)
        self._axis_index = [(AXES.index(a.name), a) for a in self.held_axes] + [
            (AXES.index(name), axis) for name, axis in named
        ]

    @property
    def mode(self) -> str:
        """``"pattern"`` if any axis continues a pattern, else ``"line"``."""
        return "pattern" if any(a.mode == "pattern" for a in self.axes) else "line"

    @property
    def period_s(self) -> float | None:
        """The continued pattern's period (s): the shortest of the axes'; None for a line."""
        periods = [p for p in (getattr(a, "period_s", None) for a in self.axes) if p]
        return min(periods) if periods else None

    @property
    def travel_velocity(self) -> np.ndarray:
        """The continued travel velocity, (x, y, z) in mm/s (0 on a held axis)."""
        out = np.zeros(3)
        for name, axis in self._named:
            if name in AXES[:3]:
                out[AXES.index(name)] = float(axis.slope_mm_per_s)
        return out

    @property
    def confidence(self) -> float | None:
        """The method's confidence in the pattern; None if the method gives none.

        The default method's is the cross-validated share of the motion predicted.
        """
        value = self.info.get("confidence")
        return None if value is None else float(value)

    def axis(self, name: str) -> AxisExtrapolation:
        """The extrapolation of the axis with this name."""
        for axis_name, axis in self._named:
            if axis_name == name:
                return axis
        raise KeyError(
            f"axis {name!r} is not extrapolated (extrapolated: "
            f"{', '.join(n for n, _ in self._named)})"
        )

    def sample_into(self, k: float, out: np.ndarray) -> None:
        """Write the pose k samples after activation into ``out`` (shape (6,)), constant time."""
        out[:] = self.last_pose
        for index, axis in self._axis_index:
            out[index] = axis.value(k)

    def sample(self, k: float) -> np.ndarray:
        """The pose k samples after activation (k = 0 is the activation sample itself)."""
        out = np.empty(len(AXES))
        self.sample_into(k, out)
        return out

    def horizon(self, k: np.ndarray) -> np.ndarray:
        """Poses at many sample indices after activation, vectorised: shape (len(k), 6)."""
        k = np.asarray(k, dtype=float)
        out = np.tile(self.last_pose, (k.size, 1))
        for index, axis in self._axis_index:
            out[:, index] = axis.values(k)
        return out

    def summary(self) -> dict[str, Any]:
        """The fit as a JSON-ready dictionary (the ``--json`` output of the CLI).

        Keys: ``method``, ``mode`` (``"line"`` or ``"pattern"``), ``sample_time_s``,
        ``period_s`` (:attr:`period_s`), ``travel_mm_s`` (:attr:`travel_velocity`, x y z),
        ``fit_ms`` (:attr:`fit_s` in ms, None if not measured), ``axes`` (per axis: ``mode``,
        ``residual_rms_mm``, ``slope_mm_per_s``, ``period_s`` and the method's own keys),
        and the method's facts (``info``), among them ``confidence`` (None if the method
        gives none) and ``fit_window_s``.
        """
        return {
            "method": self.method,
            "mode": self.mode,
            "sample_time_s": self.sample_time,
            "period_s": self.period_s,
            "travel_mm_s": [float(v) for v in self.travel_velocity],
            "fit_ms": None if self.fit_s is None else 1e3 * self.fit_s,
            "confidence": None,
            "axes": {name: axis.summary() for name, axis in self._named},
            **{key: _plain(value) for key, value in self.info.items()},
        }


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
