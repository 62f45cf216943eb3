"""The one registry of extrapolation methods: names to factories with one signature.

The core methods are listed here explicitly (no module registers itself by being
imported); peer methods (``teleweld.evaluate``) add themselves with :func:`register_method`,
through the same factory signature, so the suite, the CLI and the controller build every
method the same way: ``make_method(name, params, axes=...)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from teleweld.extrapolation._improved import acf_spline_method
from teleweld.extrapolation._method import Method, paper_method
from teleweld.extrapolation._params import ExtrapolationParams
from teleweld.extrapolation._teleweld import teleweld_method

__all__ = [
    "CORE_METHODS",
    "DEFAULT_METHOD",
    "METHODS",
    "MethodFactory",
    "make_method",
    "register_method",
]

MethodFactory = Callable[..., Method]
"""``factory(params: ExtrapolationParams | None = None, *, axes: Sequence[str]) -> Method``."""

METHODS: dict[str, MethodFactory] = {
    "paper": paper_method,
    "acf-spline": acf_spline_method,
    "teleweld": teleweld_method,
}
"""Methods by name: :func:`make_method` builds one, :func:`register_method` adds one."""

CORE_METHODS: tuple[str, ...] = ("paper", "acf-spline", "teleweld")
"""The methods of this package (the others in :data:`METHODS` are registered peers)."""

DEFAULT_METHOD = "teleweld"
"""The method used unless another is asked for (see :func:`teleweld_method`)."""


def register_method(name: str, factory: MethodFactory) -> None:
    """Add a method to :data:`METHODS` under ``name``.

    Parameters
    ----------
    name : str
        The method's name (what ``--method`` takes); a core method's name cannot be taken.
    factory : callable
        ``factory(params=None, *, axes=("y", "z"))`` returning a :class:`Method`.

    Raises
    ------
    ValueError
        If ``name`` is empty, a core method's, or registered to another factory.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"a method name must be a non-empty string, got {name!r}")
    if name in CORE_METHODS:
        raise ValueError(f"{name!r} is a core method and cannot be replaced")
    if not callable(factory):
        raise ValueError(f"the factory of method {name!r} must be callable, got {factory!r}")
    known = METHODS.get(name)
    if known is not None and known is not factory:
        raise ValueError(f"method {name!r} is already registered to {known!r}")
    METHODS[name] = factory


def make_method(
    name: str = DEFAULT_METHOD,
    params: ExtrapolationParams | None = None,
    *,
    axes: Sequence[str] = ("y", "z"),
) -> Method:
    """Build the extrapolation method registered under ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`METHODS`.
    params : ExtrapolationParams, optional
        Its parameters.
    axes : sequence of str
        Extrapolated axes: y and z, or x, y and z for pipes and corrugated sheet (the
        paper's future work).

    Returns
    -------
    Method
        The method, ready to ``fit``.
    """
    try:
        factory = METHODS[name]
    except KeyError:
        raise ValueError(
            f"unknown method {name!r}; choose one of {', '.join(sorted(METHODS))}"
        ) from None
    return factory(params, axes=tuple(axes))
