"""The cell's configuration in a session log, and back: what a replay builds its cell from.

A log stores the :class:`~teleweld.cell.CellSettings` the session ran with as JSON in its
``teleweld`` metadata record (key ``cell_settings``), section by section: ``cell`` (the
settings' own scalars), ``controller`` (the controller's scalars), ``extrapolation``,
``limits``, ``filter`` and ``box``. JSON writes a float as its shortest repr, so every value
reads back bit for bit. :func:`settings_from_log` rebuilds the settings and applies
``section.key=value`` overrides, each value parsed as a TOML value (``0.5``, ``true``,
``"paper"``, ``[1, 2]``; a bare word is a string).
"""

from __future__ import annotations

import dataclasses
import json
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any

from teleweld.cell import CellSettings

__all__ = [
    "SETTINGS_KEY",
    "SETTINGS_SECTIONS",
    "settings_from_json",
    "settings_json",
    "settings_with",
]

SETTINGS_KEY = "cell_settings"
"""Key of the settings in the log's ``teleweld`` metadata record."""

SETTINGS_SECTIONS = ("cell", "controller", "extrapolation", "limits", "filter", "box")
"""The sections of the stored settings (and of a ``--set section.key=value``)."""


def _scalars(obj: Any) -> dict[str, Any]:
    """The fields of a dataclass that are not dataclasses themselves, JSON-ready."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        if not f.init:
            continue
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            continue
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def settings_json(settings: CellSettings) -> str:
    """The settings as one JSON object of sections (see the module docstring).

    Parameters
    ----------
    settings : CellSettings
        The cell's settings.

    Returns
    -------
    str
        JSON text; floats round-trip exactly.
    """
    controller = settings.controller
    sections = {
        "cell": _scalars(settings),
        "controller": _scalars(controller),
        "extrapolation": _scalars(controller.extrapolation),
        "limits": _scalars(controller.limits),
        "filter": _scalars(settings.filter),
        "box": _scalars(settings.box),
    }
    return json.dumps(sections, allow_nan=True)


def _replace(obj: Any, values: Mapping[str, Any], section: str) -> Any:
    """``dataclasses.replace`` with stored values (lists back to tuples where they were)."""
    names = {f.name: f for f in dataclasses.fields(obj) if f.init}
    given: dict[str, Any] = {}
    for key, value in values.items():
        if key not in names:
            known = ", ".join(sorted(k for k in names if not _nested(obj, k)))
            raise ValueError(f"[{section}] has no key {key!r} (known: {known})")
        if _nested(obj, key):
            raise ValueError(f"[{section}] {key} is a section of its own: use --set {key}.…")
        given[key] = _typed(value, typing.get_type_hints(type(obj))[key], f"[{section}] {key}")
    try:
        return dataclasses.replace(obj, **given)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"[{section}]: {exc}") from None


def _typed(value: Any, hint: Any, name: str) -> Any:
    """``value`` as the field's annotated type, or a ValueError naming ``name``.

    The types are bool, int, float, str, a tuple (of floats), or one of those or None; a
    dataclass does not check them, so without this ``--set x.flag=maybe`` would be taken.
    """
    options = typing.get_args(hint) if isinstance(hint, types.UnionType) else (hint,)
    if value is None and type(None) in options:
        return None
    kind = next(o for o in options if o is not type(None))
    origin = typing.get_origin(kind) or kind
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ValueError(f"{name} must be a list, got {value!r}")
        if float not in typing.get_args(kind):
            return tuple(value)
        if all(_is_number(v) for v in value):
            return tuple(float(v) for v in value)
        raise ValueError(f"{name} must be a list of numbers, got {list(value)!r}")
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ValueError(f"{name} must be true or false, got {value!r}")
    if kind is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if kind is float:
        if _is_number(value):
            return float(value)
        raise ValueError(f"{name} must be a number, got {value!r}")
    if kind is str and not isinstance(value, str):
        raise ValueError(f"{name} must be a string, got {value!r}")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _nested(obj: Any, name: str) -> bool:
    return dataclasses.is_dataclass(getattr(obj, name))


def _build(sections: Mapping[str, Mapping[str, Any]]) -> CellSettings:
    unknown = sorted(set(sections) - set(SETTINGS_SECTIONS))
    if unknown:
        raise ValueError(
            f"unknown settings section {unknown[0]!r} (known: {', '.join(SETTINGS_SECTIONS)})"
        )
    base = CellSettings()
    controller = base.controller
    extrapolation = _replace(
        controller.extrapolation, sections.get("extrapolation", {}), "extrapolation"
    )
    limits = _replace(controller.limits, sections.get("limits", {}), "limits")
    controller = _replace(
        dataclasses.replace(controller, extrapolation=extrapolation, limits=limits),
        sections.get("controller", {}),
        "controller",
    )
    settings = dataclasses.replace(
        base,
        controller=controller,
        filter=_replace(base.filter, sections.get("filter", {}), "filter"),
        box=_replace(base.box, sections.get("box", {}), "box"),
    )
    return _replace(settings, sections.get("cell", {}), "cell")


def settings_from_json(text: str) -> CellSettings:
    """Rebuild the settings that :func:`settings_json` wrote.

    Parameters
    ----------
    text : str
        The JSON text.

    Returns
    -------
    CellSettings
        The same settings (a key the stored text lacks keeps today's default).

    Raises
    ------
    ValueError
        If the text is not such JSON, or a value is refused by its dataclass.
    """
    try:
        sections = json.loads(text)
    except ValueError as exc:
        raise ValueError(f"the stored cell settings are not JSON ({exc})") from None
    if not isinstance(sections, dict) or not all(isinstance(v, dict) for v in sections.values()):
        raise ValueError("the stored cell settings must be a JSON object of sections")
    return _build(sections)


def _value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string (e.g. a method name)


def settings_with(settings: CellSettings, overrides: Sequence[str]) -> CellSettings:
    """The settings with ``section.key=value`` overrides applied, in order.

    Parameters
    ----------
    settings : CellSettings
        The recorded settings.
    overrides : sequence of str
        E.g. ``"controller.method=paper"``, ``"extrapolation.fit_window_s=10"``.

    Returns
    -------
    CellSettings
        The new settings.

    Raises
    ------
    ValueError
        For an override that is not ``section.key=value``, an unknown section or key, or a
        value its dataclass refuses; the message names the override.
    """
    sections = json.loads(settings_json(settings))
    for item in overrides:
        name, sep, raw = item.partition("=")
        section, dot, key = name.strip().partition(".")
        if not sep or not dot or not key:
            raise ValueError(f"--set {item!r}: expected section.key=value")
        if section not in SETTINGS_SECTIONS:
            raise ValueError(
                f"--set {item!r}: unknown section {section!r} "
                f"(known: {', '.join(SETTINGS_SECTIONS)})"
            )
        sections[section][key.strip()] = _value(raw.strip())
        try:
            _build(sections)
        except ValueError as exc:
            raise ValueError(f"--set {item!r}: {exc}") from None
    return _build(sections)
