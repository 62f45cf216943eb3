"""Errors raised when a recording cannot be extrapolated."""

from __future__ import annotations

__all__ = ["ExtrapolationError", "InsufficientDataError", "NoPatternError"]


class ExtrapolationError(ValueError):
    """The fit window cannot be turned into an extrapolation; the message says why."""


class InsufficientDataError(ExtrapolationError):
    """Too few samples for the fit: the message says how much there is and how much is needed."""


class NoPatternError(ExtrapolationError):
    """The residual is above the tremor threshold but no periodic pattern can be found in it."""
